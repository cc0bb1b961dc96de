"""``run``: a batch of trajectories padded, cast, sharded over the devices and simulated."""

from __future__ import annotations

import functools

import jax
import numpy as np

from ..runtime import require_dtype
from ..simulate import (
    Observer,
    Params,
    RecordSpec,
    Structure,
    allowed_unbatched,
    batch_size,
    cast_params,
    pad_batch,
    shard_params,
    shared_leaves,
    unbatch,
)
from ..simulate import simulate as _simulate

# Rows per device in one call of the compiled scan, per platform (``sub_batch="auto"``); a larger
# batch runs as consecutive equal sub-batches. On CPU one call of 50 000 rows per device streams
# every step's arrays through memory instead of cache: at B = 100 000, 2048 per device ran
# 1.28-1.43x the one call, 1024 and 4096 less (studies/benchmark/README.md, "Sub-batches").
# No limit elsewhere (a GPU wants the whole batch at once; not measured).
SUB_BATCH = {"cpu": 2048}


def devices_for(B: int, devices=None) -> list:
    """The devices a batch of ``B`` rows runs on: ``devices``, or as many local devices as give
    each at least two rows (XLA compiles a batch of one into different, scalar code)."""
    return list(devices) if devices is not None else jax.local_devices()[: max(1, B // 2)]


def prepare(
    params: Params, dtype, devices=None, rows: int = 0, unbatched: tuple[bool, ...] | None = None
) -> tuple[Params, int]:
    """Pad a batch so each device holds the same number (>= 2) of trajectories, and at least
    ``rows`` in all, cast it to ``dtype`` and place it on the devices (see ``devices_for``); the
    leaves flagged in ``unbatched`` become their first row's value (on every device). Returns the
    params and the original batch size."""
    devs = devices_for(batch_size(params), devices)
    params, B = pad_batch(params, len(devs), minimum=max(rows, 2 * len(devs)))
    params = unbatch(cast_params(params, dtype), unbatched)
    if len(devs) > 1:
        params = shard_params(params, devs, unbatched)
    return params, B


def unbatched_leaves(
    structure: Structure,
    params: Params,
    observer: Observer,
    record: RecordSpec | None = None,
    shared: tuple[bool, ...] | None = None,
) -> tuple[bool, ...] | None:
    """The leaves of a batch ``simulate`` takes unbatched: those flagged in ``shared`` (the
    caller's claim, e.g. a study's constants) that hold the same bytes in every row of this batch
    and that ``allowed_unbatched`` shows give every row's numbers bit for bit. None: none."""
    here = shared_leaves(params) if shared is not None else None
    if shared is None or here is None:
        return None
    flags = tuple(a and b for a, b in zip(shared, here, strict=True))
    if not any(flags):
        return None
    dtype = np.dtype(structure.jnp_dtype)  # as cast_params casts: integers kept, the rest to the run's float
    avals = tuple(
        (np.shape(x)[1:], (d if np.issubdtype(d, np.integer) else dtype).str)
        for d, x in ((np.asarray(x).dtype, x) for x in jax.tree.leaves(params))
    )
    return _allowed(structure, observer, record, jax.tree.structure(params), avals, flags)  # type: ignore[arg-type]  # observers are static, hashable (simulate's jit)


@functools.lru_cache(maxsize=64)
def _allowed(structure, observer, record, treedef, avals, flags):
    shapes = jax.tree.unflatten(treedef, [jax.ShapeDtypeStruct((2, *s), np.dtype(d)) for s, d in avals])
    return allowed_unbatched(lambda p, f: _simulate(structure, p, observer, record, False, f), shapes, flags)


def _run_once(structure, params, observer, record, devs, rows=0, shared=None):
    B = batch_size(params)
    params, _ = pad_batch(params, len(devs), minimum=max(rows, 2 * len(devs)))  # as prepare pads
    unbatched = unbatched_leaves(structure, params, observer, record, shared)
    params, _ = prepare(params, structure.jnp_dtype, devs, rows, unbatched)
    res, recs = _simulate(structure, params, observer, record, False, unbatched)
    stats = {c: np.asarray(res[c])[:B] for c in observer.columns}
    recs = None if recs is None else {c: np.asarray(v)[:B] for c, v in recs.items()}
    return stats, recs


def run(
    structure: Structure,
    params: Params,
    observer: Observer,
    record: RecordSpec | None = None,
    devices=None,
    sub_batch: int | str | None = "auto",
    shared: tuple[bool, ...] | None = None,
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray] | None]:
    """Simulate a batch; returns ``(stats, records)`` as dicts of NumPy arrays.

    ``params`` leaves have a leading axis B. ``stats[name]`` has shape ``(B,)`` for each name in
    ``observer.columns``; ``records[channel]`` has shape ``(B, n_records)``, or ``records`` is
    None without ``record``. The batch is split over ``devices`` (see ``prepare``); a batch of
    more than ``sub_batch`` rows per device runs as consecutive, equal sub-batches of at most
    that size (``"auto"``: ``SUB_BATCH`` of the devices' platform; None: one call). A row does
    not depend on the device count, the batch size, the sub-batch size or its position in the
    batch.

    ``shared`` (one flag per leaf of ``params``, ``jax.tree.leaves`` order; a study passes
    ``Study.shared``): leaves the caller holds equal in every row. Those that are, in this batch,
    and that ``allowed_unbatched`` admits are passed unbatched (``unbatched_leaves``): what
    depends on them alone is computed once per step instead of once per row, and every row's
    numbers stay bit for bit what they are without ``shared``. Its value is part of the compiled
    program: keep it fixed across the calls of one study.

    ``structure.engine = "fused"`` runs the batch as one generated CPU kernel (``usvjax.fused``:
    the same statistics; ``devices`` and ``sub_batch`` do not apply); what that engine cannot
    run (recording, float32, a primitive it has no rule for) runs here, after one line saying why.
    """
    require_dtype(structure.jnp_dtype)
    if structure.engine == "fused":
        from .. import fused

        try:
            return fused.run(structure, params, observer, record)
        except fused.Unsupported as why:
            fused.report_fallback(why)
    B = batch_size(params)
    devs = devices_for(B, devices)
    if sub_batch == "auto":
        sub_batch = SUB_BATCH.get(devs[0].platform)
    if sub_batch is not None and (not isinstance(sub_batch, int) or sub_batch < 2):
        raise ValueError(f'sub_batch must be >= 2 rows per device, "auto" or None, got {sub_batch!r}')
    calls = 1 if sub_batch is None else -(-B // (sub_batch * len(devs)))
    if calls == 1:
        return _run_once(structure, params, observer, record, devs, shared=shared)
    # equal sub-batches, each a multiple of the device count: under one row per device and call is padding
    per_call = -(-B // calls)
    size = -(-per_call // len(devs)) * len(devs)
    params = jax.tree.map(np.asarray, params)
    parts = [
        _run_once(
            structure,
            jax.tree.map(lambda x, lo=lo: x[lo : lo + size], params),
            observer,
            record,
            devs,
            rows=size,
            shared=shared,
        )
        for lo in range(0, B, size)
    ]
    stats = {c: np.concatenate([s[c] for s, _ in parts]) for c in observer.columns}
    recs = None if record is None else {c: np.concatenate([r[c] for _, r in parts]) for c in parts[0][1]}
    return stats, recs


def compile(
    structure: Structure,
    params: Params,
    observer: Observer,
    record: RecordSpec | None = None,  # noqa: A001
    devices=None,
    shared: tuple[bool, ...] | None = None,
):
    """Ahead-of-time version of ``run`` for one call (for timing compile and run apart; no
    sub-batches): returns ``(compiled, prepared_params, B)``; ``compiled(prepared_params)`` gives
    the raw ``(results, records)`` of the padded batch (its first B rows are the batch's)."""
    require_dtype(structure.jnp_dtype)
    B = batch_size(params)
    devs = devices_for(B, devices)
    padded, _ = pad_batch(params, len(devs), minimum=2 * len(devs))
    unbatched = unbatched_leaves(structure, padded, observer, record, shared)
    params, _ = prepare(padded, structure.jnp_dtype, devs, 0, unbatched)
    return _simulate.lower(structure, params, observer, record, False, unbatched).compile(), params, B
