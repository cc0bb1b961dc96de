"""Counter-based random numbers of the sea (current, waves, gusts), drawn from the trajectory's key.

Like the disturbance's (``_disturbance_random.uniforms``), every number depends only on the
trajectory's key, a *stream tag* and a counter (the step index, or a component index for the
numbers drawn once at t = 0): Threefry-2x32 on the key folded with the tag, with inputs
(counter, j). The tags are distinct from the disturbance's inputs (whose first input word is the
step index under the unfolded key), so the sea's draws are independent of the disturbance's and
nothing depends on batch layout, chunk size, device count or how steps are grouped.
"""

from __future__ import annotations

import jax.numpy as jnp
from jax.extend.random import threefry_2x32

TAG_STEP = 0x5EA0_0001  # per-step normals (current speed and direction, wave filter)
TAG_INIT = 0x5EA0_0002  # numbers drawn once per trajectory (initial states, gust phases)


def fold_in(key, tag: int):
    """``jax.random.fold_in(key, tag)`` of a raw key, bit for bit, written as what it computes for
    Threefry keys: ``threefry_2x32(key, threefry_seed(tag))`` = ``threefry_2x32(key, [0, tag])``
    for a 32-bit ``tag`` (jax 0.10, ``jax/_src/random/threefry2x32.py``: ``_threefry_fold_in``,
    ``_threefry_seed``; ``tests/test_sea.py`` checks the equality). Written out, the program
    holds no typed-key operations, which the fused engine does not translate."""
    return threefry_2x32(jnp.asarray(key, jnp.uint32), jnp.array([0, tag], jnp.uint32))


def _words(key, tag: int, counters, n_blocks: int):
    """Threefry words (K, 2 n_blocks) for counters (K,) under ``fold_in(key, tag)``."""
    k = fold_in(key, tag)
    K = counters.shape[0]
    x0 = jnp.repeat(counters.astype(jnp.uint32), n_blocks)
    x1 = jnp.tile(jnp.arange(n_blocks, dtype=jnp.uint32), K)
    y = threefry_2x32(k, jnp.concatenate([x0, x1]))
    n = K * n_blocks
    return jnp.stack([y[:n], y[n:]], axis=-1).reshape(K, 2 * n_blocks)


def uniforms(key, tag: int, counters, n: int, dtype):
    """Uniforms on (0, 1), shape (K, n), for counters (K,): u = (word + 1/2) 2^-32."""
    w = _words(key, tag, counters, (n + 1) // 2)[:, :n]
    return (w.astype(dtype) + 0.5) * (1.0 / 4294967296.0)


def normals(key, tag: int, counters, n: int, dtype):
    """Standard normals (K, n) by Box-Muller on pairs of ``uniforms``."""
    m = 2 * ((n + 1) // 2)
    u = uniforms(key, tag, counters, m, dtype)
    rad = jnp.sqrt(-2.0 * jnp.log(u[:, 0::2]))
    ang = 2.0 * jnp.pi * u[:, 1::2]
    return jnp.concatenate([rad * jnp.cos(ang), rad * jnp.sin(ang)], axis=-1)[:, :n]


def step_normals(key, k, n: int, dtype):
    """The ``n`` standard normals of step ``k`` (n,)."""
    return normals(key, TAG_STEP, jnp.reshape(jnp.asarray(k, jnp.int32), (1,)), n, dtype)[0]
