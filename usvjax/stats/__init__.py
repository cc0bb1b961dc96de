"""The statistics layer: one place for every statistic a study, a report, a comparison or a
search states (numpy, pandas and scipy only; nothing else of usvjax is imported here).

- the statistic columns, declared once (``Column``, ``TRAJECTORY_COLUMNS``, ``summary_columns``);
- group summaries of trajectory rows (``summarize``, ``success``);
- binomial intervals (``wilson``, ``clopper_pearson``, ``proportion``);
- paired inference (``mcnemar_exact``, ``wilcoxon_hl``, ``paired_bootstrap``);
- rank correlation with exact small-sample p-values (``spearman``) and multiplicity
  (``holm``, ``benjamini_hochberg``).

Every procedure returns a small named result (scipy.stats style) and cites its source in its module.
"""

from ._binomial import ProportionResult, clopper_pearson, proportion, wilson
from ._columns import (
    DERIVED,
    GROUP_COLUMNS,
    SUMMARY_FUNCTIONS,
    TRAJECTORY_COLUMNS,
    UNITS,
    Column,
    columns_markdown,
    compared,
    sensitivity_metrics,
    summarised,
    summary_columns,
)
from ._correlation import SpearmanResult, spearman
from ._multiplicity import benjamini_hochberg, holm
from ._paired import BootstrapResult, McNemarResult, WilcoxonResult, mcnemar_exact, paired_bootstrap, wilcoxon_hl
from ._summary import metric_values, success, summarize

__all__ = [
    "DERIVED",
    "GROUP_COLUMNS",
    "SUMMARY_FUNCTIONS",
    "TRAJECTORY_COLUMNS",
    "UNITS",
    "BootstrapResult",
    "Column",
    "McNemarResult",
    "ProportionResult",
    "SpearmanResult",
    "WilcoxonResult",
    "benjamini_hochberg",
    "clopper_pearson",
    "columns_markdown",
    "compared",
    "holm",
    "mcnemar_exact",
    "metric_values",
    "paired_bootstrap",
    "proportion",
    "sensitivity_metrics",
    "spearman",
    "success",
    "summarised",
    "summarize",
    "summary_columns",
    "wilcoxon_hl",
    "wilson",
]
