"""Success rate against an environment axis: the current speed, the wind speed or the sea state.

For every swept axis of ``SUCCESS_AXES`` the report shows the success (``converged``) fraction at
each of the axis' values with its Wilson 95 % score interval, one line per variant (each
combination of the categorical ``[sweep.variants]`` keys, e.g. ``vessel.kind`` and
``controller.kind``), pooled over the other swept axes and the seeds; and, per variant, the
largest value up to which every trajectory converged (the tolerated current speed or sea state).

Generic over the axis: any study that sweeps one of these keys gets the section, whatever its
name. The numbers are plain pandas on the trajectory rows (``success_by_axis``,
``tolerated``), so a test can check them against a hand computation.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ..study import wilson
from ._labels import axis_label, fmt, fmt_rate, short
from ._study_figures import save

SUCCESS_AXES = ("current.speed", "wind.speed", "waves.sea_state", "waves.hs")
"""Swept keys against which the report draws the success rate (an environment's strength)."""

TABLE_COLUMNS = ("variant", "group", "value", "n", "converged", "rate", "lo", "hi")


def success_axes(axes: Sequence[str], traj: pd.DataFrame) -> list[str]:
    """The swept axes of ``SUCCESS_AXES`` with at least two values, in the study's order."""
    return [k for k in axes if k in SUCCESS_AXES and traj[k].nunique() > 1]


def group_labels(variants: Sequence[dict]) -> list[str]:
    """A label per variant: its values of the variant keys joined by ' / ' ('all' with none)."""
    return [" / ".join(str(x) for x in v.values()) or "all" for v in variants]


def success_by_axis(traj: pd.DataFrame, axis: str, variants: Sequence[dict] = ({},)) -> pd.DataFrame:
    """Per (variant, value of ``axis``), pooled over everything else: ``n`` trajectories,
    ``converged`` (the count that converged; a diverged one counts as a failure), ``rate`` =
    converged / n and its Wilson 95 % interval ``lo``, ``hi``. ``group`` is the variant's label
    (``group_labels``). Rows sorted by variant, then value."""
    work = pd.DataFrame(
        {
            "variant": traj["variant"].to_numpy(np.int64),
            "value": traj[axis].to_numpy(np.float64),
            "conv": traj["converged"].to_numpy(bool).astype(np.int64),
        }
    )
    g = work.groupby(["variant", "value"], sort=True)["conv"]
    out = pd.DataFrame({"n": g.size(), "converged": g.sum()}).reset_index()
    out["rate"] = out["converged"] / out["n"]
    lo, hi = wilson(out["converged"].to_numpy(), out["n"].to_numpy())
    out["lo"], out["hi"] = lo, hi
    labels = group_labels(variants)
    out["group"] = [labels[int(v)] if int(v) < len(labels) else str(int(v)) for v in out["variant"]]
    return out[list(TABLE_COLUMNS)]


def tolerated(table: pd.DataFrame) -> pd.DataFrame:
    """Per variant of a ``success_by_axis`` table: ``limit`` the largest value up to which every
    trajectory converged at it and at every smaller value (NaN when the smallest value already
    fails), ``first_fail`` the smallest value with a failure (NaN: none), its ``fail_rate`` (the
    success rate there) and ``recovers``: whether some value above ``first_fail`` is back at 100 %."""
    rows = []
    for (v, grp), t in table.groupby(["variant", "group"], sort=True):
        t = t.sort_values("value")
        full = (t["converged"] == t["n"]).to_numpy()
        vals = t["value"].to_numpy(np.float64)
        k = int(np.argmin(full)) if not full.all() else len(full)  # index of the first failing value
        rows.append(
            {
                "variant": int(v),  # type: ignore[call-overload]  # a groupby key: the variant number
                "group": grp,
                "limit": vals[k - 1] if k > 0 else np.nan,
                "first_fail": vals[k] if k < len(full) else np.nan,
                "fail_rate": float(t["rate"].iloc[k]) if k < len(full) else np.nan,
                "recovers": bool(full[k + 1 :].any()) if k < len(full) else False,
            }
        )
    return pd.DataFrame(rows, columns=["variant", "group", "limit", "first_fail", "fail_rate", "recovers"])


def fig_success_axis(
    table: pd.DataFrame,
    axis: str,
    variants: Sequence[dict],
    path: Path,
    tag: str,
    success_text: str,
    name: str | None = None,
) -> tuple[Path, str]:
    """Success rate with its Wilson interval against ``axis`` (``name``: its name in the caption,
    default its short name): one panel per value of the first variant key when there are two or
    more (lines: the other keys), else one panel."""
    keys = list(variants[0]) if variants else []
    if len(keys) >= 2:  # panels: the variant key with the fewest values; lines: the others
        first = min(keys, key=lambda k: len({str(v[k]) for v in variants}))
        rest = [k for k in keys if k != first]
        panels = list(dict.fromkeys(str(v[first]) for v in variants))
        panel_of = [panels.index(str(v[first])) for v in variants]
        line_label = [" / ".join(str(v[k]) for k in rest) for v in variants]
    else:
        first, rest = None, []
        panels, panel_of, line_label = [""], [0] * len(variants), group_labels(variants)
    ncol = 2 if len(panels) == 4 else min(3, len(panels))
    nrow = -(-len(panels) // ncol)
    fig = Figure(figsize=(4.6 * ncol + 0.6, 3.6 * nrow + 0.8))
    axs = fig.subplots(nrow, ncol, squeeze=False, sharey=True)
    colour = {lab: f"C{i % 10}" for i, lab in enumerate(dict.fromkeys(line_label))}  # the same in every panel
    xs = np.sort(table["value"].unique())
    step = float(np.min(np.diff(xs))) if len(xs) > 1 else 1.0
    for p, ax in enumerate(axs.flat):
        if p >= len(panels):
            ax.axis("off")
            continue
        mine = [v for v in range(len(variants)) if panel_of[v] == p]
        for j, v in enumerate(mine):
            t = table[table["variant"] == v].sort_values("value")
            if not len(t):
                continue
            dx = (j - (len(mine) - 1) / 2) * 0.15 * step  # side by side, so the intervals do not hide
            x = t["value"].to_numpy(np.float64) + dx
            y = t["rate"].to_numpy(np.float64)
            err = np.maximum(
                np.vstack([y - t["lo"].to_numpy(np.float64), t["hi"].to_numpy(np.float64) - y]), 0.0
            )  # rounding at 0 and 1
            ax.errorbar(
                x,
                y,
                yerr=err,
                marker="o",
                ms=4,
                lw=1.3,
                capsize=2.5,
                color=colour[line_label[v]],
                label=line_label[v] or "all",
            )
        ax.set_xlabel(axis_label(axis))
        ax.set_ylim(-0.04, 1.04)
        ax.set_xticks(xs)
        ax.set_xticklabels([f"{x:g}" for x in xs], fontsize=8, rotation=45 if len(xs) > 8 else 0)
        ax.grid(alpha=0.3)
        if panels[p]:
            ax.set_title(f"{first} = {panels[p]}", fontsize=10)
        ax.legend(fontsize=7, loc="best", title=" / ".join(rest) or None, title_fontsize=7)
    for ax in axs[:, 0]:
        ax.set_ylabel("success rate (converged) [-]")
    n = int(table["n"].iloc[0]) if table["n"].nunique() == 1 else None
    cap = (
        f"Success rate ({success_text}, not diverged) against {name or short(axis)}, pooled over the other swept "
        "inputs and the seeds"
        + (f" ({n} trajectories per point)" if n else "")
        + ", with Wilson 95 % intervals; one line per variant (drawn slightly apart so that the intervals "
        "do not hide each other)."
    )
    return save(fig, path, cap, tag), cap


def limit_text(r) -> str:
    """The tolerated value of one ``tolerated`` row, in words."""
    if np.isnan(r["limit"]):
        return f"fails already at the smallest value ({fmt(r['first_fail'])})"
    if np.isnan(r["first_fail"]):
        return f"every trajectory converged up to the largest value ({fmt(r['limit'])})"
    return (
        f"every trajectory converged up to {fmt(r['limit'])}; success {fmt(r['fail_rate'], 3)} at "
        f"{fmt(r['first_fail'])}" + (" (some larger value is back at 100 %)" if r["recovers"] else "")
    )


def write_sections(doc) -> None:
    """One report section per swept axis of ``SUCCESS_AXES`` (``doc``: the report's draft)."""
    d = doc.d
    for axis in success_axes(d.axes, d.traj):
        variants = d.manifest.variants
        table = success_by_axis(d.traj, axis, variants)
        name, stem = d.label(axis), d.stem(axis)  # unique among the swept axes: current.speed, wind.speed
        doc.section(f"Success rate against {name}")
        others = [k for k in d.axes if k != axis]
        doc.text(
            f"Success (converged) fraction at each value of `{axis}` with its Wilson 95 % interval, per "
            + ("variant (" + ", ".join(f"`{k}`" for k in d.variant_keys) + ")" if d.variant_keys else "study")
            + (
                ", pooled over " + ", ".join(f"`{k}`" for k in others) + " and the seeds."
                if others
                else ", pooled over the seeds."
            )
        )
        png = doc.out / f"success_vs_{stem}.png"
        doc.figure(*fig_success_axis(table, axis, variants, png, d.tag, d.success_text, name))
        tol = tolerated(table)
        group = " / ".join(d.variant_keys) or "group"  # the order of the values in each label
        doc.table(
            [group, "all converged up to", "first value with a failure", "success there"],
            [[r["group"], fmt(r["limit"]), fmt(r["first_fail"]), fmt(r["fail_rate"], 3)] for _, r in tol.iterrows()],
            f"Largest {name} up to which every trajectory converged (at it and at every smaller value), "
            "and the first value with a failure ('–': none / already at the smallest).",
        )
        doc.table(
            [group, name, "converged / n", "success rate [95 % CI]"],
            [
                [
                    r["group"],
                    fmt(r["value"]),
                    f"{int(r['converged'])} / {int(r['n'])}",
                    fmt_rate(r["rate"], r["lo"], r["hi"]),
                ]
                for _, r in table.iterrows()
            ],
            f"Success rate per value of {name} (all rows: `success_vs_{stem}.csv`).",
        )
        doc.csv(table, f"success_vs_{stem}.csv")
        doc.findings.append(
            f"Success against {name}"
            + (f" ({group})" if d.variant_keys else "")
            + ": "
            + "; ".join((f"{r['group']}: " if d.variant_keys else "") + limit_text(r) for _, r in tol.iterrows())
            + "."
        )
