"""Data parallelism: a batch split over all local devices along the trajectory axis.

Every operation in the loop is per trajectory, so XLA partitions the program with no
communication; rows are the same bit for bit as on one device (as long as each device holds at
least two trajectories, see ``pad_batch``).
"""

from __future__ import annotations

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from ._problem import Params, batch_size


def batch_sharding(devices=None) -> NamedSharding:
    """Sharding that splits axis 0 (trajectories) over ``devices`` (default: all local ones)."""
    devs = list(devices) if devices is not None else jax.local_devices()
    return NamedSharding(Mesh(np.array(devs), ("batch",)), PartitionSpec("batch"))


def pad_batch(params: Params, multiple: int, minimum: int = 1) -> tuple[Params, int]:
    """Pad the batch (repeating its last row) to a multiple of ``multiple`` and at least
    ``minimum`` rows. Returns the padded params and the original size."""
    B = batch_size(params)
    target = max(minimum, -(-B // multiple) * multiple)
    if target == B:
        return params, B
    idx = np.concatenate([np.arange(B), np.full(target - B, B - 1)])
    return jax.tree.map(lambda x: np.asarray(x)[idx], params), B


def shard_params(params: Params, devices=None, shared: tuple[bool, ...] | None = None) -> Params:
    """Place a batch on the devices, split along the trajectory axis (its size must divide); the
    leaves flagged in ``shared`` (one row's value, no batch axis) are replicated on each."""
    split = batch_sharding(devices)
    if shared is None:
        return jax.device_put(params, split)
    whole = NamedSharding(split.mesh, PartitionSpec())
    leaves, treedef = jax.tree.flatten(params)
    return jax.tree.unflatten(
        treedef, [jax.device_put(x, whole if f else split) for x, f in zip(leaves, shared, strict=True)]
    )


def unbatch(params: Params, shared: tuple[bool, ...] | None) -> Params:
    """``params`` with each leaf flagged in ``shared`` replaced by its first row."""
    if shared is None:
        return params
    leaves, treedef = jax.tree.flatten(params)
    return jax.tree.unflatten(treedef, [x[0] if f else x for x, f in zip(leaves, shared, strict=True)])


def shared_leaves(params: Params) -> tuple[bool, ...] | None:
    """One flag per leaf of a batch (``jax.tree.leaves`` order): True where every row holds the
    same value, bit for bit (the random key never). None when no leaf is (or B < 2). The fused
    engine reads the flagged leaves once per block instead of once per trajectory; the XLA engine
    takes those a study declares shared unbatched (``usvjax.batch.run``'s ``shared``)."""
    if batch_size(params) < 2:
        return None
    flags = [x is not params.key and _rows_equal(np.asarray(x)) for x in jax.tree.leaves(params)]
    return tuple(flags) if any(flags) else None


def _rows_equal(a: np.ndarray) -> bool:
    """Whether every row of ``a`` has the bytes of its first (so -0.0 differs from 0.0)."""
    if a.ndim == 0:
        return False
    raw = np.ascontiguousarray(a).view(np.uint8).reshape(a.shape[0], -1)
    return bool(np.all(raw == raw[:1]))
