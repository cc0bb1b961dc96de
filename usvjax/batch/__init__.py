"""The one entry every batch runs through: keys, padding, sharding over devices, sub-batches, the scan."""

from ._keys import MAX_INDEX, trajectory_keys
from ._run import SUB_BATCH, compile, devices_for, prepare, run, unbatched_leaves

__all__ = ["MAX_INDEX", "SUB_BATCH", "compile", "devices_for", "prepare", "run", "trajectory_keys", "unbatched_leaves"]
