"""Probe (i): where the fused kernel's time goes, by removing one part of the generated source.

The bench problem (``benchmarks/_usvjax.py``: the paper's closed loop, TrackingError) through
``usvjax.fused.run_fused`` with its defaults; before Numba compiles it, the generated module's
source is edited: ``nohash`` replaces each Threefry-2x32 call by one multiply, ``notrig`` each
polynomial sin/cos and atan2 by one operation, ``both`` does both, ``nouniform`` computes the
step's uniform prelude (time, reference: once per block and step) at the first step only, ``fma``
lets LLVM contract multiplies and adds into FMA instructions (Numba's ``fastmath={"contract"}``: the
arithmetic itself changes, last bits), ``none`` nothing. The results are WRONG except for ``none``
(and last bits of ``fma``): only the rates mean something (best of 3, B trajectories x T s;
its own compile cache under the temp folder, one per ablation).

    PYTHONPATH=. python benchmarks/probes/fused_ablations.py none|nohash|notrig|both|nouniform|fma [B] [T]

One-off measurement: run 2026-12-24 23:25 UTC, idle (the table in docs/explanation/fused-engine.md,
"Where the time goes"; benchmarks/results/issue23-2026-12-24-fused-ablations.txt; ``nouniform``
2026-12-25: benchmarks/results/issue23-2026-12-25-xla-shared.txt; ``fma`` 2026-12-25:
benchmarks/results/issue23-2026-12-25c-levers.txt); not smoke-tested
(tests/test_bench_probes.py): a Numba compile of ~35 s per ablation.
"""

from __future__ import annotations

import os
import re
import sys
import tempfile
import time

ABLATION = sys.argv[1] if len(sys.argv) > 1 else "none"
os.environ["USVJAX_CACHE_DIR"] = os.path.join(tempfile.gettempdir(), f"usvjax-fused-ablation-{ABLATION}", "jax")
from usvjax.runtime import configure  # noqa: E402

configure()
import jax  # noqa: E402
import numpy as np  # noqa: E402

import usvjax.fused._run as fused_run  # noqa: E402
from benchmarks import _usvjax as row  # noqa: E402
from benchmarks._problem import BenchProblem  # noqa: E402
from usvjax.fused import Options  # noqa: E402
from usvjax.metrics import TrackingError  # noqa: E402

THREEFRY = re.compile(r"_threefry2x32\(([^,]+), ([^,]+), ([^,]+), ([01])\)")
SINCOS = re.compile(r"_psincos\(([^()]+)\)")
ATAN2 = re.compile(r"_patan2\(([^,]+), ([^()]+)\)")


def _first_step_only(text: str) -> str:
    """The step's uniform prelude (between ``for k in range(n_steps):`` and its lane loop) under
    ``if k == 0:``: its values then stay those of the first step."""
    lines = text.split("\n")
    i = next(n for n, line in enumerate(lines) if line.strip().startswith("for k in range(n_steps)"))
    j = next(n for n in range(i + 1, len(lines)) if lines[n].strip().startswith("for j in range("))
    indent = " " * (len(lines[i]) - len(lines[i].lstrip()) + 4)
    prelude = ["    " + line for line in lines[i + 1 : j]]
    return "\n".join([*lines[: i + 1], indent + "if k == 0:", *prelude, *lines[j:]])


def ablate(text: str) -> str:
    """The generated source with the chosen parts replaced by one operation each."""
    if ABLATION == "nouniform":
        return _first_step_only(text)
    if ABLATION == "fma":
        head = "@nb.njit(cache=True, error_model='numpy', nogil=True)"
        assert head in text
        return text.replace(head, head[:-1] + ", fastmath={'contract'})")
    if ABLATION in ("nohash", "both"):
        text = THREEFRY.sub(r"((\3 * 2654435761 + \4) & 4294967295, (\3 ^ \1) & 4294967295)", text)
    if ABLATION in ("notrig", "both"):
        text = SINCOS.sub(r"(\1 * 0.999), (1.0 - \1)", text)
        text = ATAN2.sub(r"(\1 - \2)", text)
    return text


def main() -> int:
    batch = int(sys.argv[2]) if len(sys.argv) > 2 else 8000
    duration = float(sys.argv[3]) if len(sys.argv) > 3 else 150.0
    load = fused_run.load
    fused_run.load = lambda text: load(ablate(text))
    problem = BenchProblem(batch=batch, duration=duration)
    structure, params = row.structure(problem, "float64", False), row.params(problem, False)
    observer, opts = TrackingError(), Options()
    fused_run.run_fused(structure, jax.tree.map(lambda a: np.asarray(a)[:2], params), observer, opts)  # compile
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        fused_run.run_fused(structure, params, observer, opts)
        best = min(best, time.perf_counter() - t0)
    steps = batch * int(round(duration / problem.dt))
    print(f"{ABLATION}: {steps / best / 1e6:.2f} M/s ({best / steps * 1e9 * 2:.2f} core-ns per traj-step)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
