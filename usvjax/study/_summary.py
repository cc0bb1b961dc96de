"""Convergence statistics per sweep point (and variant) from the trajectory rows: the
statistics layer's group summary (``usvjax.stats.summarize``) per (variant, point).

Diverged trajectories count in ``n`` and ``n_diverged`` and as failures of ``converged``; they
are left out of every error, convergence-time, chattering and effort statistic.
"""

from __future__ import annotations

import pandas as pd

from ..stats import summarised, summary_columns, wilson
from ..stats import summarize as _summarize

SUMMARY_COLUMNS = summarised()
"""The per-trajectory columns the summary reads (besides the group columns and the flags)."""

SUMMARY_STATS = summary_columns()
"""Statistic columns of ``summary.parquet`` (after the group and input columns)."""

__all__ = ["SUMMARY_COLUMNS", "SUMMARY_STATS", "summarize", "wilson"]


def summarize(df: pd.DataFrame, input_columns: list[str] | tuple = ()) -> pd.DataFrame:
    """One row per (variant, point): the group columns, the swept inputs, ``SUMMARY_STATS``."""
    return _summarize(df, ("variant", "point"), input_columns)
