"""One chunk of a study computed: the rows of its trajectory part and of its records part.

The same function runs in the ``usvjax sweep`` process and on a Dask worker, so a part is bit
for bit the same wherever it was computed.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .. import config as cfg
from ..batch import run
from ..metrics import Statistics
from ._model import Chunk, Study, record_samples


def recorded(study: Study, chunk: Chunk) -> np.ndarray:
    """Global indices of the chunk's trajectories that are recorded (the first ``n_record``)."""
    return np.arange(chunk.start, min(chunk.stop, study.n_record))


def n_samples(study: Study) -> int:
    """Samples per recorded trajectory: every ``record.every`` steps plus the final time."""
    return record_samples(study.n_steps, study.record.every)  # type: ignore[union-attr]  # asked of recording studies


def compute_chunk(study: Study, chunk: Chunk) -> tuple[pd.DataFrame, pd.DataFrame | None]:
    """``(trajectories, records or None)`` of one chunk (padded to the study's chunk size)."""
    idx = np.arange(chunk.start, chunk.stop, dtype=np.int64)
    rec_idx = recorded(study, chunk) if study.record is not None else np.arange(0)
    # one run per chunk: recording does not change any statistic, bit for bit
    # (tests/test_disturbance.py::test_recording_does_not_change_results)
    observer = Statistics(  # Statistics() without [requirements] and [thrusters]
        cfg.build_requirements(study.resolved), saturation=cfg.uses_thrusters(study.resolved)
    )
    stats, recs = run(
        study.structure(chunk.variant),
        study.params(study.padded(chunk)),
        observer,
        study.record if rec_idx.size else None,
        shared=study.shared(chunk.variant),  # the variant's constants: computed once per step, bit for bit
    )
    n = idx.size
    df = pd.DataFrame(study.inputs(idx))
    for c in observer.columns:  # usvjax.metrics.COLUMNS, then rho_/ok_/t_<name> of each requirement
        df[c] = stats[c][:n]
    rec_df = None
    if rec_idx.size:
        assert study.record is not None and recs is not None  # rec_idx is empty unless study.record is set
        m = rec_idx.size
        n_t = recs["t"].shape[1]
        ids = study.inputs(np.repeat(rec_idx, n_t))
        rec_df = pd.DataFrame({k: ids[k] for k in ("trajectory", "point", "variant", "seed")})
        rec_df["sample"] = np.tile(np.arange(n_t, dtype=np.int64), m)
        for c in study.record.channels:
            rec_df[c] = recs[c][:m].reshape(-1)
    return df, rec_df
