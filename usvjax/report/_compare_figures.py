"""The figures of the comparison of a study's variants: one ECDF figure per compared metric (one
curve per variant) and the success rates with their Wilson intervals. Each ``fig_*`` writes one
PNG (caption and provenance tag drawn on it) and returns its path and caption.

Figures are ``matplotlib.figure.Figure`` objects (no pyplot, no global backend)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ._analysis import finite, ok_rows
from ._data import StudyData
from ._labels import METRICS, fmt
from ._study_figures import save, use_log


def colours(n: int) -> list:
    """One colour per variant: matplotlib's cycle up to 10, tab20 (cycled) above."""
    if n <= 10:
        return [f"C{v}" for v in range(n)]
    from matplotlib import colormaps

    return [colormaps["tab20"](v % 20) for v in range(n)]


def fig_comparison_ecdf(d: StudyData, metric: str, labels, path: Path, same_draws: bool = True) -> tuple[Path, str]:
    """Empirical CDF of ``metric`` with one curve per variant over its non-diverged trajectories."""
    n = d.n_variants
    colour = colours(n)
    fig = Figure(figsize=(7.0, 4.6))
    ax = fig.subplots()
    n_left = []
    for v in range(n):
        rows = d.traj[d.traj["variant"] == v]
        x = np.sort(finite(ok_rows(rows)[metric]))
        n_left.append(len(rows) - x.size)
        if x.size:
            ax.step(
                x,
                np.arange(1, x.size + 1) / x.size,
                where="post",
                color=colour[v],
                lw=1.5,
                label=f"{labels[v]} (n = {x.size})",
            )
    if use_log(ok_rows(d.traj)[metric]):
        ax.set_xscale("log")
    ax.set_xlabel(METRICS[metric][0])
    ax.set_ylabel("fraction of trajectories ≤ x [-]")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    cap = (
        f"Empirical CDF of {METRICS[metric][0]}, one curve per variant over its non-diverged trajectories "
        f"(n in the legend; left out, diverged or non-finite: {', '.join(map(str, n_left))}); "
        + ("all variants on the same draws" if same_draws else "the variants NOT on the same draws")
        + "; lower is better (a curve further left and up)."
    )
    return save(fig, path, cap, d.tag), cap


def fig_comparison_success(d: StudyData, labels, variants: pd.DataFrame, path: Path) -> tuple[Path, str]:
    """The success rate of each variant with its Wilson 95 % interval (``variants``:
    ``_compare.variant_stats``)."""
    n = d.n_variants
    fig = Figure(figsize=(7.0, 1.6 + 0.45 * n))
    ax = fig.subplots()
    y = np.arange(n)
    rate = variants["converged"].to_numpy(np.float64)
    err = np.vstack(
        [rate - variants["converged_lo"].to_numpy(np.float64), variants["converged_hi"].to_numpy(np.float64) - rate]
    )
    # usvjax.stats.wilson returns bounds that contain the rate: both error bars are >= 0
    ax.barh(y, rate, color=colours(n), alpha=0.45)
    ax.errorbar(rate, y, xerr=err, fmt="none", ecolor="k", capsize=3, lw=1)
    for v in range(n):
        ax.text(
            0.02,
            v,
            f"{labels[v]}: {fmt(rate[v], 3)} ({int(variants['n_converged'].iloc[v])}/{int(variants['n'].iloc[v])})",
            va="center",
            fontsize=8,
        )
    ax.set_yticks([])
    ax.invert_yaxis()
    ax.set_xlim(0, 1.02)
    ax.set_xlabel("success rate (converged within the band at T) [-]")
    ax.grid(alpha=0.3, axis="x")
    cap = (
        "Success rate per variant with its Wilson 95 % interval; a diverged trajectory counts as a failure "
        f"({int(d.traj['diverged'].sum())} diverged in all)."
    )
    return save(fig, path, cap, d.tag), cap
