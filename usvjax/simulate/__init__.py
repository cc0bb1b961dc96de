"""Fixed-step RK4 simulation of the closed loop on ``lax.scan``, batched with ``vmap``."""

from ..runtime import fusion_barrier
from ._closed_loop import (
    OdeState,
    Sample,
    SimState,
    draw_noise,
    init,
    observation,
    plant_derivative,
    sample_at,
    step,
    times,
    vector_field,
)
from ._loop import (
    CHANNELS,
    ENGINE_CHANNELS,
    ENGINE_COLUMNS,
    Observer,
    RecordSpec,
    channel_values,
    channels_of,
    simulate,
)
from ._loop import _final as final_sample  # the final sample and finalize of one trajectory (for usvjax.fused)
from ._loop import _trajectory_step as trajectory_step  # one step of simulate's scan (for usvjax.fused)
from ._problem import InitialOffset, Params, Structure, batch_size, cast_params, stack_params, trajectory_key
from ._rk4 import rk4_step
from ._sharding import batch_sharding, pad_batch, shard_params, shared_leaves, unbatch
from ._unbatched import allowed_unbatched

__all__ = [
    "allowed_unbatched",
    "CHANNELS",
    "ENGINE_CHANNELS",
    "ENGINE_COLUMNS",
    "InitialOffset",
    "Observer",
    "OdeState",
    "Params",
    "RecordSpec",
    "Sample",
    "SimState",
    "Structure",
    "batch_sharding",
    "batch_size",
    "cast_params",
    "channel_values",
    "channels_of",
    "draw_noise",
    "final_sample",
    "fusion_barrier",
    "init",
    "observation",
    "rk4_step",
    "trajectory_step",
    "pad_batch",
    "plant_derivative",
    "sample_at",
    "shard_params",
    "shared_leaves",
    "simulate",
    "stack_params",
    "step",
    "times",
    "trajectory_key",
    "unbatch",
    "vector_field",
]
