"""Probe (k): what the engine's Threefry noise draw costs the XLA engine (issue 23, item 3).

The bench's usvjax problem (uniform disturbance per step, TrackingError, ``shared_leaves`` as the
bench passes them) compiled three times, with the uniforms of ``usvjax.model._disturbance_random``
drawn by: ``threefry`` the engine's own (two Threefry-2x32 blocks per step, Salmon et al. 2011);
``hash`` a cheaper counter-based hash, two rounds of C. Wellons' ``lowbias32`` integer hash per
32-bit word, ``h(h(c + k0) ^ k1)`` with the counter c = 4 i + j (i the sample, j the word, (k0, k1)
the trajectory's key: a third of Threefry's integer operations); ``none`` the constant 1/2 (no draw:
the floor). Only ``threefry`` gives the engine's numbers: the others measure cost. The variants run
interleaved ``rounds`` times; the best rate of each is printed (M trajectory-steps/s).

    PYTHONPATH=. python benchmarks/probes/noise_draw.py [B] [T] [rounds]

One-off measurement: run 2026-12-25 (benchmarks/results/issue23-2026-12-25c-levers.txt); not
smoke-tested (tests/test_bench_probes.py): it measures, and it has nothing to check.
"""

from __future__ import annotations

import os
import sys


def _lowbias32(x):
    """C. Wellons' lowbias32 (hash-prospector): xorshift-multiply, 32-bit."""
    import jax.numpy as jnp

    x = x ^ (x >> 16)
    x = x * jnp.uint32(0x7FEB352D)
    x = x ^ (x >> 15)
    x = x * jnp.uint32(0x846CA68B)
    return x ^ (x >> 16)


def _hash_uniforms(params, key, ks, dt, dtype):
    import jax.numpy as jnp

    from usvjax.model._disturbance_random import sample_index

    i = sample_index(ks, dt, params)
    k = jnp.asarray(key, jnp.uint32)
    c = (4 * i[:, None] + jnp.arange(4, dtype=jnp.uint32)).astype(jnp.uint32)
    words = _lowbias32(_lowbias32(c + k[0]) ^ k[1])
    return (words.astype(dtype) + 0.5) * (1.0 / 4294967296.0)


def _no_uniforms(params, key, ks, dt, dtype):
    import jax.numpy as jnp

    return jnp.full((ks.shape[0], 4), 0.5, dtype)


def main() -> int:
    batch = int(sys.argv[1]) if len(sys.argv) > 1 else 10_000
    duration = float(sys.argv[2]) if len(sys.argv) > 2 else 20.0
    rounds = int(sys.argv[3]) if len(sys.argv) > 3 else 3
    os.environ.setdefault("USVJAX_CACHE_DIR", "off")
    from usvjax.runtime import configure

    configure()
    import jax

    import usvjax.model._disturbance_random as rnd
    from benchmarks import _usvjax
    from benchmarks._problem import BenchProblem
    from usvjax.batch import compile as compile_batch
    from usvjax.metrics import TrackingError
    from usvjax.simulate import shared_leaves

    sys.path.insert(0, os.path.dirname(__file__))
    from _timing import interleaved, machine_load

    problem = BenchProblem(batch=batch, duration=duration)
    structure, params = _usvjax.structure(problem), _usvjax.params(problem)
    engine_uniforms = rnd.uniforms
    variants = {"threefry": engine_uniforms, "hash": _hash_uniforms, "none": _no_uniforms}
    runs = {}
    print(machine_load(), flush=True)
    for name, draw in variants.items():
        rnd.uniforms = draw  # read when the program is traced (compile)
        try:
            compiled, prepared, _ = compile_batch(structure, params, TrackingError(), shared=shared_leaves(params))
        finally:
            rnd.uniforms = engine_uniforms

        def go(c=compiled, p=prepared):
            return jax.block_until_ready(c(p))

        go()
        runs[name] = go
    best = interleaved(runs, rounds)
    steps = problem.trajectory_steps
    print(f"XLA engine, B = {batch}, T = {duration:g} s, best of {rounds}, {machine_load()}:")
    for name in runs:
        ratio = best["threefry"] / best[name]
        print(f"  {name:9s} {steps / best[name] / 1e6:7.2f} M/s  {best[name] / steps * 1e9:6.1f} ns  {ratio:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
