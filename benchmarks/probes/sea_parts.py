"""Probe (i): what each section of the sea costs, in the XLA and the fused engine (issue 23, item 4).

The bench's usvjax problem (TrackingError observer, ``shared_leaves`` as the bench passes them)
with the sea sections of the ``usvjax-env`` row switched on one at a time and together
(``benchmarks._usvjax.ENV_NUMBERS``; ``off`` = no sea). Each variant is compiled once, then the
variants run interleaved ``rounds`` times; the best rate of each is printed (M trajectory-steps/s)
with ns per trajectory-step (wall, all cores) and the increase over ``off``.

    PYTHONPATH=. python benchmarks/probes/sea_parts.py ENGINE [B] [T] [rounds] [variants]
        ENGINE: xla | fused; variants e.g. off,waves=jonswap,wind=gusts,current=constant+wind=gusts+waves=jonswap

One-off measurement: run 2026-12-25 (results in benchmarks/results/issue23-2026-12-25b-sea-parts.txt);
not smoke-tested (tests/test_bench_probes.py): the fused kernels of the sea compile for 1-9 minutes.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import time

DEFAULT = "off,current=constant,waves=jonswap,wind=constant,wind=gusts,current=constant+wind=gusts+waves=jonswap"


def _variant(name: str, problem):
    from benchmarks import _usvjax
    from usvjax.model import Sea

    if name == "off":
        return _usvjax.structure(problem), _usvjax.params(problem)
    kinds = {"current": "none", "wind": "none", "waves": "none"}
    for part in name.split("+"):
        section, kind = part.split("=")
        kinds[section] = kind
    structure = dataclasses.replace(_usvjax.structure(problem), environment=Sea(**kinds, dt=problem.dt))
    return structure, _usvjax.params(problem, env=True)


def main() -> int:
    engine = sys.argv[1] if len(sys.argv) > 1 else "xla"
    batch = int(sys.argv[2]) if len(sys.argv) > 2 else 10_000
    duration = float(sys.argv[3]) if len(sys.argv) > 3 else 20.0
    rounds = int(sys.argv[4]) if len(sys.argv) > 4 else 3
    names = (sys.argv[5] if len(sys.argv) > 5 else DEFAULT).split(",")
    os.environ.setdefault("USVJAX_CACHE_DIR", "off")
    from usvjax.runtime import configure

    configure()
    import jax
    import numpy as np

    from benchmarks._problem import BenchProblem
    from usvjax.batch import compile as compile_batch
    from usvjax.metrics import TrackingError
    from usvjax.simulate import shared_leaves

    sys.path.insert(0, os.path.dirname(__file__))
    from _timing import interleaved

    problem = BenchProblem(batch=batch, duration=duration)
    runs = {}
    for name in names:
        structure, params = _variant(name, problem)
        t0 = time.perf_counter()
        if engine == "fused":
            from usvjax.fused import Options, run_fused

            small = jax.tree.map(lambda a: np.asarray(a)[:2], params)
            run_fused(structure, small, TrackingError(), Options.from_env())

            def go(s=structure, p=params):
                return run_fused(s, p, TrackingError(), Options.from_env())
        else:
            compiled, prepared, _ = compile_batch(structure, params, TrackingError(), shared=shared_leaves(params))

            def go(c=compiled, p=prepared):
                return jax.block_until_ready(c(p))

        runs[name] = go
        print(f"{name}: compile {time.perf_counter() - t0:.0f} s", flush=True)
    best = interleaved(runs, rounds)
    steps = problem.trajectory_steps
    base = best.get("off")
    print(f"{engine} engine, B = {batch}, T = {duration:g} s, best of {rounds}:")
    for name in names:
        ns = best[name] / steps * 1e9
        more = f", +{ns - base / steps * 1e9:.1f} over off" if base is not None and name != "off" else ""
        print(f"  {name:48s} {steps / best[name] / 1e6:7.2f} M/s  {ns:6.1f} ns per trajectory-step{more}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
