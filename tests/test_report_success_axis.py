"""The report's success rate against an environment axis (current speed, sea state): the table's
fractions and Wilson intervals against a hand computation on a synthetic trajectory frame, the
tolerated value per variant, the PNG, and the section in a real ``usvjax report`` (slow)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from usvjax.report import SUCCESS_AXES, StudyData, fig_success_axis, success_by_axis, success_sections, tolerated
from usvjax.study import Manifest, wilson

PNG = b"\x89PNG\r\n\x1a\n"
Z = 1.959963984540054


def _wilson_by_hand(k: int, n: int) -> tuple[float, float]:
    """Wilson score interval written out (Wilson 1927; e.g. Agresti & Coull 1998, eq. 2)."""
    p = k / n
    c = (p + Z * Z / (2 * n)) / (1 + Z * Z / n)
    h = Z / (1 + Z * Z / n) * math.sqrt(p * (1 - p) / n + Z * Z / (4 * n * n))
    return max(c - h, 0.0), min(c + h, 1.0)


# converged counts out of 10 per (variant, speed): 5 directions x 2 seeds per speed
COUNTS = {0: {0.0: 10, 0.5: 8, 1.0: 0}, 1: {0.0: 10, 0.5: 10, 1.0: 10}, 2: {0.0: 9, 0.5: 10, 1.0: 3}}
VARIANTS = (
    {"vessel.kind": "paper", "controller.kind": "paper"},
    {"vessel.kind": "paper", "controller.kind": "los"},
    {"vessel.kind": "otter", "controller.kind": "paper"},
)


def _frame() -> pd.DataFrame:
    rows = []
    for v, by_speed in COUNTS.items():
        for speed, k in by_speed.items():
            for j in range(10):
                ok = j < k
                rows.append(
                    {
                        "variant": v,
                        "current.speed": speed,
                        "current.direction": 90.0 * (j // 2),
                        "seed": j % 2,
                        "converged": ok,
                        "diverged": (not ok) and j % 3 == 0,
                    }
                )
    df = pd.DataFrame(rows).sample(frac=1.0, random_state=3).reset_index(drop=True)  # order must not matter
    df.insert(0, "trajectory", np.arange(len(df)))
    return df


def test_wilson_known_value():
    lo, hi = wilson(8, 10)
    assert (round(float(lo), 3), round(float(hi), 3)) == (0.490, 0.943)  # the textbook 8/10 interval
    # closed forms at the edges: k = n gives [n / (n + z^2), 1], k = 0 gives [0, z^2 / (n + z^2)]
    assert wilson(10, 10)[0] == pytest.approx(10 / (10 + Z * Z), rel=1e-12)
    assert wilson(0, 10)[1] == pytest.approx(Z * Z / (10 + Z * Z), rel=1e-12)


def test_table_equals_hand_computation():
    t = success_by_axis(_frame(), "current.speed", VARIANTS)
    assert len(t) == 9
    assert list(t["group"].unique()) == ["paper / paper", "paper / los", "otter / paper"]
    for _, r in t.iterrows():
        k = COUNTS[int(r["variant"])][float(r["value"])]
        assert (int(r["n"]), int(r["converged"])) == (10, k)
        assert r["rate"] == k / 10
        lo, hi = _wilson_by_hand(k, 10)
        assert r["lo"] == pytest.approx(lo, abs=1e-12) and r["hi"] == pytest.approx(hi, abs=1e-12)
    r = t[(t["variant"] == 0) & (t["value"] == 0.5)].iloc[0]
    assert (round(r["lo"], 3), round(r["hi"], 3)) == (0.490, 0.943)


def test_tolerated_value_per_variant():
    tol = tolerated(success_by_axis(_frame(), "current.speed", VARIANTS)).set_index("variant")
    assert tol.loc[0, "limit"] == 0.0 and tol.loc[0, "first_fail"] == 0.5 and tol.loc[0, "fail_rate"] == 0.8
    assert tol.loc[1, "limit"] == 1.0 and math.isnan(tol.loc[1, "first_fail"])  # never fails
    # fails at the smallest value already, 100 % at 0.5 again: no limit, flagged as recovering
    assert math.isnan(tol.loc[2, "limit"]) and tol.loc[2, "first_fail"] == 0.0 and tol.loc[2, "recovers"]
    assert not tol.loc[0, "recovers"]


class _Doc:
    """The part of the report's draft that the section writes to."""

    def __init__(self, d, out):
        self.d, self.out = d, out
        self.sections, self.texts, self.tables, self.figures, self.csvs, self.findings = [], [], [], [], [], []

    def section(self, title):
        self.sections.append(title)

    def text(self, text):
        self.texts.append(text)

    def table(self, header, rows, caption):
        self.tables.append((header, rows, caption))

    def figure(self, path, caption):
        self.figures.append(path)

    def csv(self, frame, name):
        frame.to_csv(self.out / name, index=False)
        self.csvs.append(self.out / name)


def _study(tmp_path) -> StudyData:
    man = Manifest.from_dict(
        tmp_path,
        {
            "study": "synthetic",
            "config_hash": "0" * 16,
            "status": "complete",
            "inputs": ["vessel.kind", "controller.kind", "current.speed", "current.direction"],
            "variants": list(VARIANTS),
            "config": {"metrics": {"band": 0.5, "psi_band": 0.5}},
        },
    )
    return StudyData(man, _frame(), pd.DataFrame(), None)


def test_section_figure_and_tables(tmp_path):
    doc = _Doc(_study(tmp_path), tmp_path)
    success_sections(doc)
    assert doc.sections == ["Success rate against speed"]  # direction is not an environment-strength axis
    (png,) = doc.figures
    assert png.name == "success_vs_speed.png" and png.read_bytes()[:8] == PNG and png.stat().st_size > 5000
    limits, rates = doc.tables
    assert limits[0][0] == rates[0][0] == "vessel.kind / controller.kind"  # how to read "paper / los"
    assert limits[1][0] == ["paper / paper", "0", "0.5", "0.8"]
    assert limits[1][1] == ["paper / los", "1", "–", "–"]
    row = next(r for r in rates[1] if r[:2] == ["paper / paper", "0.5"])
    assert row[2:] == ["8 / 10", "0.8 [0.49, 0.943]"]
    assert pd.read_csv(doc.csvs[0]).shape == (9, 8)
    assert doc.findings[0].startswith("Success against speed (vessel.kind / controller.kind): paper / paper: ")
    assert "paper / paper: every trajectory converged up to 0; success 0.8 at 0.5" in doc.findings[0]


def test_figure_one_panel_without_variants(tmp_path):
    df = _frame()
    df = df[df["variant"] == 0].assign(variant=0, **{"waves.sea_state": lambda x: x["current.speed"] * 4})
    t = success_by_axis(df, "waves.sea_state")
    assert list(t["group"].unique()) == ["all"] and list(t["value"]) == [0.0, 2.0, 4.0]
    p, cap = fig_success_axis(t, "waves.sea_state", ({},), tmp_path / "s.png", "tag", "e(T) ≤ 0.5 m")
    assert p.read_bytes()[:8] == PNG and "Wilson 95 %" in cap and "10 trajectories per point" in cap
    assert "waves.sea_state" in SUCCESS_AXES and "current.speed" in SUCCESS_AXES


@pytest.mark.slow
def test_report_has_the_section(tmp_path):
    """A real (tiny) study over current.speed with two controllers: the report has the figure and the
    table, and its numbers equal the trajectory rows."""
    from usvjax.cli import main
    from usvjax.report import write_report
    from usvjax.study import read_trajectories

    cfg = tmp_path / "tcur.toml"
    cfg.write_text("""
[study]
name = "tcur"
chunk_size = 4
[simulation]
duration = 4.0
dt = 0.05
seed = 5
[current]
kind = "constant"
[metrics]
settle_time = 2.0
[sweep]
method = "grid"
seeds = 2
[sweep.axes]
"current.speed" = [0.0, 3.0]
[sweep.variants]
"controller.kind" = ["paper", "los"]
""")
    assert main(["sweep", str(cfg), "--out", str(tmp_path / "out")]) == 0
    rep = write_report(tmp_path / "out" / "tcur", tmp_path / "report")
    md = rep.markdown.read_text()
    assert "Success rate against speed" in md and "](success_vs_speed.png)" in md
    assert (tmp_path / "report" / "success_vs_speed.png").read_bytes()[:8] == PNG
    traj = read_trajectories(tmp_path / "out" / "tcur")
    got = pd.read_csv(tmp_path / "report" / "success_vs_speed.csv")
    for _, r in got.iterrows():
        sub = traj[(traj["variant"] == r["variant"]) & (traj["current.speed"] == r["value"])]
        assert (r["n"], r["converged"]) == (len(sub), int(sub["converged"].sum()))


def test_comparison_figure_at_rates_0_and_1(tmp_path):
    """A rate of 1 (10 / 10) lies 1e-16 above its Wilson upper bound in floating point: the
    comparison figure of the variants must still draw (it raised 'xerr must not contain negative
    values' on configs/current_limit.toml)."""
    from usvjax.report._compare_figures import fig_comparison_success

    variants = pd.DataFrame({"converged": [1.0, 0.0, 0.8], "n_converged": [10, 0, 8], "n": [10, 10, 10]})
    variants["converged_lo"], variants["converged_hi"] = wilson(variants["n_converged"], variants["n"])
    p, _ = fig_comparison_success(_study(tmp_path), ["a", "b", "c"], variants, tmp_path / "c.png")
    assert p.read_bytes()[:8] == PNG
