"""Probe (j): the fused kernel's step lane loop split into one loop per RK4 stage (loop fission).

The tuned kernel runs one short lane loop per RK4 stage; the generated kernel runs the whole step in
one lane loop (~700 statements per lane). If the long loop were bound by the latency of its
dependency chain (four stages in sequence, each through a polynomial sin/cos), shorter loops whose
iterations the core can overlap would run faster. This probe takes the bench problem's generated
source (``benchmarks/_usvjax.py``, TrackingError, ``usvjax.fused.run_fused`` defaults), cuts the
step's lane loop before each lane ``_psincos`` after the first (the stages' headings), passes the
values a later piece reads through a scratch buffer (types from Numba's ``inspect_types`` of the
unsplit kernel) and runs both kernels alternately on the same batch: the split results must equal
the unsplit ones bit for bit (the same statements in the same order), only the rate differs.

    PYTHONPATH=. python benchmarks/probes/fused_fission.py [B] [T] [pairs]

One-off measurement: run 2026-12-25 (benchmarks/results/issue23-2026-12-25c-levers.txt); not
smoke-tested (tests/test_bench_probes.py): two Numba compiles of ~35-60 s.
"""

from __future__ import annotations

import io
import os
import re
import sys
import tempfile
import time

os.environ["USVJAX_CACHE_DIR"] = os.path.join(tempfile.gettempdir(), "usvjax-fused-fission", "jax")
from usvjax.runtime import configure  # noqa: E402

configure()
import numpy as np  # noqa: E402

import usvjax.fused._run as fused_run  # noqa: E402
from benchmarks import _usvjax as row  # noqa: E402
from benchmarks._problem import BenchProblem  # noqa: E402
from usvjax.fused import Options  # noqa: E402
from usvjax.metrics import TrackingError  # noqa: E402

NAME = re.compile(r"\b[a-z]+\d+_(?:\d+|s|c|p)\b|\bs\d+\b")
LOAD = re.compile(r"^[pc]\d+_\d+ = ")


def local_types(module) -> dict[str, str]:
    """name -> Numba type of the locals of the compiled ``block``."""
    buf = io.StringIO()
    module.block.inspect_types(file=buf)
    out: dict[str, str] = {}
    for m in re.finditer(r"#   ([a-z][A-Za-z0-9_]*) = .* :: ([a-z0-9]+)\n", buf.getvalue()):
        out.setdefault(m.group(1), m.group(2))
    return out


def _convert(name: str, kind: str, src: str | None = None) -> str:
    """The float64 to store for ``name`` (``src`` None), or the load of it from ``src``."""
    if src is None:
        return name if kind == "float64" else f"(1.0 if {name} else 0.0)" if kind == "bool" else f"_i64_as_f64({name})"
    return src if kind == "float64" else f"({src} != 0.0)" if kind == "bool" else f"_f64_as_i64({src})"


def split(text: str, kinds: dict[str, str]) -> str:
    """``text`` with the step's lane loop cut before its 2nd, 3rd, 4th lane ``_psincos``."""
    lines = text.split("\n")
    i = next(n for n, ln in enumerate(lines) if ln.strip().startswith("for k in range(n_steps)"))
    j = next(n for n in range(i + 1, len(lines)) if lines[n].strip().startswith("for j in range("))
    head, ind = lines[j], " " * (len(lines[j]) - len(lines[j].lstrip()) + 4)
    end = next(n for n in range(j + 1, len(lines)) if not lines[n].startswith(ind))
    body = [ln[len(ind) :] for ln in lines[j + 1 : end]]
    assert not any(ln.startswith(" ") for ln in body), "control flow in the lane body: not split"
    loads = {ln.split(" = ")[0]: ln for ln in body if LOAD.match(ln)}
    rest = [ln for ln in body if not LOAD.match(ln)]
    cuts = [n for n, ln in enumerate(rest) if "_psincos(" in ln][1:]
    pieces = [rest[a:b] for a, b in zip([0, *cuts], [*cuts, len(rest)], strict=True)]
    home: dict[str, int] = {}  # where each local is defined
    for p, piece in enumerate(pieces):
        for ln in piece:
            lhs = ln.split(" = ", 1)[0]
            if not lhs.startswith(("BUF[", "RF[", "RI[")):
                home.update({nm.strip(): p for nm in lhs.split(",")})
    slot: dict[str, int] = {}
    spill: list[list[str]] = [[] for _ in pieces]
    reads: list[set[str]] = []
    for p, piece in enumerate(pieces):
        used = {nm for ln in piece for nm in NAME.findall(ln.split(" = ", 1)[-1])}
        used |= {nm for ln in piece if ln.startswith("BUF[") for nm in NAME.findall(ln)}
        reads.append(used)
        for nm in sorted(used):
            if nm in home and home[nm] < p and nm not in slot:
                slot[nm] = len(slot)
                spill[home[nm]].append(nm)
    W = int(re.search(r"WIDTH = (\d+)", text).group(1))  # type: ignore[union-attr]
    out = []
    for p, piece in enumerate(pieces):
        ld = [loads[nm] for nm in sorted(reads[p]) if nm in loads]
        back = [
            f"{nm} = {_convert(nm, kinds[nm], f'SCR[{slot[nm] * W} + j]')}"
            for nm in sorted(reads[p])
            if home.get(nm, p) < p
        ]
        keep = [f"SCR[{slot[nm] * W} + j] = {_convert(nm, kinds[nm])}" for nm in spill[p]]
        out += [head] + [ind + ln for ln in ld + back + piece + keep]
    new = lines[:j] + out + lines[end:]
    k = next(n for n, ln in enumerate(new) if "BUF = np.empty(" in ln)
    new.insert(k + 1, new[k].split("BUF")[0] + f"SCR = np.empty({max(1, len(slot)) * W}, np.float64)")
    print(f"split: {len(pieces)} lane loops, {len(slot)} values through the scratch buffer", flush=True)
    return "\n".join(new)


def main() -> int:
    batch = int(sys.argv[1]) if len(sys.argv) > 1 else 8000
    duration = float(sys.argv[2]) if len(sys.argv) > 2 else 150.0
    pairs = int(sys.argv[3]) if len(sys.argv) > 3 else 3
    load = fused_run.load
    build = fused_run._program.__wrapped__  # one Program (kernel + XLA init) per mode, kept
    mode = ["none"]
    programs: dict = {}
    texts: dict = {}

    modules: dict = {}

    def loader(text):
        if mode[0] == "none":  # a fresh compile: inspect_types reads the types of its locals
            modules["none"] = load(text.replace("cache=True", "cache=False"))
            return modules["none"]
        if text not in texts:
            texts[text] = split(text, local_types(modules["none"]))
        return load(texts[text])

    def program(*args):
        key = (mode[0], args)
        if key not in programs:
            programs[key] = build(*args)
        return programs[key]

    fused_run.load, fused_run._program = loader, program
    problem = BenchProblem(batch=batch, duration=duration)
    structure, params = row.structure(problem, "float64", False), row.params(problem, False)
    observer, opts = TrackingError(), Options()
    steps = batch * structure.n_steps
    best = {"none": float("inf"), "split": float("inf")}
    results = {}
    for m in ("none", "split"):  # compile each kernel and its XLA init at this batch size
        mode[0] = m
        fused_run.run_fused(structure, params, observer, opts)
    for _ in range(pairs):
        for m in ("none", "split"):
            mode[0] = m
            t0 = time.perf_counter()
            results[m] = fused_run.run_fused(structure, params, observer, opts)
            best[m] = min(best[m], time.perf_counter() - t0)
    same = all(
        np.array_equal(np.asarray(results["none"][k]), np.asarray(results["split"][k]), equal_nan=True)
        for k in results["none"]
    )
    for m, t in best.items():
        print(f"{m}: {steps / t / 1e6:.2f} M/s ({t / steps * 1e9 * 2:.2f} core-ns per traj-step), best of {pairs}")
    print(f"results bit for bit equal: {same}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
