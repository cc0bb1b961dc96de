"""Figures and reports: the Monte Carlo report of a study directory (``write_report``), the
paired comparison of a study's variants (``compare`` and its tests) and the figures of one
trajectory (``trajectory_figures``); the success rate against an environment axis
(``success_by_axis``, ``tolerated``, ``fig_success_axis``).

Importing this package neither imports ``matplotlib.pyplot`` nor selects a backend: figures are
``matplotlib.figure.Figure`` objects written with ``Figure.savefig``.
"""

from ..study import TRAJECTORY_CHANNELS
from ._analysis import sensitivity
from ._compare import (
    METRICS_COMPARED,
    Comparison,
    bootstrap_ci,
    compare,
    compare_pair,
    comparison_pairs,
    mcnemar_exact,
    paired,
    variant_stats,
    wilcoxon_p,
)
from ._compare_text import paired_table, ranking_table, variant_table
from ._data import StudyData, load
from ._document import Report, write_report
from ._labels import fmt
from ._success_axis import SUCCESS_AXES, fig_success_axis, success_by_axis, tolerated
from ._success_axis import write_sections as success_sections
from ._trajectory import envelope, trajectory_figures

__all__ = ["METRICS_COMPARED", "SUCCESS_AXES", "TRAJECTORY_CHANNELS", "Comparison", "Report", "StudyData",
           "bootstrap_ci", "compare", "compare_pair", "comparison_pairs", "envelope", "fig_success_axis", "fmt",
           "load", "mcnemar_exact", "paired", "paired_table", "ranking_table", "sensitivity", "success_by_axis",
           "success_sections", "tolerated", "trajectory_figures", "variant_stats", "variant_table", "wilcoxon_p",
           "write_report"]
