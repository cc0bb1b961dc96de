"""Accuracy of the multi-output-fusion engine against the previous one, over named studies.

For each config, ``usvjax sweep`` runs twice in fresh processes, once with
``USVJAX_XLA_FUSION=xla`` (XLA's default fusion with the engine's fusion barriers: the engine
before 2026-12-16, bit for bit) and once with ``multi-output`` (the default since), into
``OUT/xla`` and ``OUT/multi-output``; then every column of ``trajectories`` and ``summary`` is
compared row by row:

* float columns: the largest relative difference |a - b| / max(|a|, |b|) over rows where both
  are finite (0 where both are 0), the number of rows above 1e-9, and whether NaN/inf sit in
  the same rows;
* bool and integer columns: the rows that differ (an outcome that flipped at a threshold);
* every trajectory above 1e-9 is listed with its outcome, e_final, psi_e(T) and max |psi_e| under
  both engines, and counted apart when its heading error reached the +-pi wrap of eq. (3)
  (max |psi_e| >= 3 rad), where the control law is discontinuous and a last-bit difference can
  send the vessel along the other branch.

    PYTHONPATH=. python studies/benchmark/fusion_accuracy.py --out out/fusion configs/uncertainty.toml \\
        configs/gain_grid.toml [--set simulation.duration=100 ...]

Prints one Markdown table row per config and study table (``trajectories``/``summary``); exits 1
if a trajectory that never came to the +-pi wrap differs by more than 1e-9 relative.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

MODES = ("xla", "multi-output")
TOL = 1e-9


def run(config: str, out: Path, sets: list[str]) -> dict[str, float]:
    walls = {}
    for mode in MODES:
        env = dict(os.environ, USVJAX_XLA_FUSION=mode, USVJAX_CACHE_DIR="off")
        cmd = [sys.executable, "-m", "usvjax", "sweep", config, "--out", str(out / mode), "--fresh"]
        for s in sets:
            cmd += ["--set", s]
        t0 = time.perf_counter()
        subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL)
        walls[mode] = time.perf_counter() - t0
    return walls


def _study_dir(root: Path) -> Path:
    (d,) = [p for p in root.iterdir() if (p / "summary.parquet").exists()]
    return d


WRAP = 3.0
"""A trajectory whose heading error reached |psi_e| >= WRAP rad came to the +-pi wrap of eq. (3),
where the control law jumps: a last-bit difference there can pick the other branch."""


def _rel(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Per-row relative difference; NaN on one side only counts as 1, NaN on both as 0."""
    den = np.maximum(np.abs(x), np.abs(y))
    with np.errstate(invalid="ignore"):
        d = np.where(den > 0, np.abs(x - y) / np.where(den > 0, den, 1.0), 0.0)
    d = np.where(np.isnan(x) & np.isnan(y), 0.0, d)
    d = np.where(np.isinf(x) & (x == y), 0.0, d)
    return np.where(np.isnan(x) ^ np.isnan(y), 1.0, np.nan_to_num(d, nan=1.0))


def compare(a: pd.DataFrame, b: pd.DataFrame) -> dict:
    """Row-by-row differences of two equal-shaped tables (see the module docstring)."""
    assert list(a.columns) == list(b.columns) and len(a) == len(b)
    worst = np.zeros(len(a))
    worst_col = np.full(len(a), "", dtype=object)
    flips = {}
    for c in a.columns:
        x, y = a[c].to_numpy(), b[c].to_numpy()
        if x.dtype.kind == "f":
            d = _rel(x, y)
            worst_col = np.where(d > worst, c, worst_col)
            worst = np.maximum(worst, d)
        elif (x != y).any() if x.dtype.kind in "biu" else not np.array_equal(x.astype(str), y.astype(str)):
            flips[c] = int((x != y).sum())
    wrap = np.zeros(len(a), dtype=bool)
    if "psi_e_max" in a:
        wrap = (a["psi_e_max"].to_numpy() >= WRAP) | (b["psi_e_max"].to_numpy() >= WRAP)
    over = worst > TOL
    rest = worst[~wrap]
    return {"rows": len(a), "max_rel": float(worst.max(initial=0.0)),
            "max_rel_col": str(worst_col[int(np.argmax(worst))]) if len(a) else "",
            "over": int(over.sum()), "over_not_wrap": int((over & ~wrap).sum()), "wrap": int(wrap.sum()),
            "max_rel_not_wrap": float(rest.max(initial=0.0)), "flips": flips, "over_rows": np.nonzero(over)[0]}


def details(a: pd.DataFrame, b: pd.DataFrame, rows) -> list[str]:
    """The rows above the tolerance: outcome, e_final and the heading error's extremes, both engines."""
    out = []
    for i in rows:
        f = {k: (a[k].iloc[i], b[k].iloc[i]) for k in ("converged", "e_final", "psi_e_final", "psi_e_max") if k in a}
        out.append(f"row {i}: " + ", ".join(f"{k} {x:.6g} / {y:.6g}" if k != "converged" else f"{k} {x} / {y}"
                                            for k, (x, y) in f.items()))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("configs", nargs="+")
    ap.add_argument("--out", default="out/fusion")
    ap.add_argument("--set", action="append", default=[], dest="sets")
    ap.add_argument("--compare-only", action="store_true", help="compare what OUT already holds")
    args = ap.parse_args(argv)
    bad = 0
    print("| config | table | rows | max rel. diff | in column | rows > 1e-9 | of them at the +-pi wrap "
          "| max rel. diff, rows off the wrap | flipped | wall s xla / m-o |")
    print("|---|---|--:|--:|---|--:|--:|--:|---|---|")
    for cfg in args.configs:
        out = Path(args.out) / Path(cfg).stem
        walls = {m: float("nan") for m in MODES} if args.compare_only else run(cfg, out, args.sets)
        dirs = {m: _study_dir(out / m) for m in MODES}
        notes = []
        for table in ("trajectories", "summary"):
            path = "trajectories" if table == "trajectories" else "summary.parquet"
            a, b = (pd.read_parquet(dirs[m] / path) for m in MODES)
            r = compare(a, b)
            if table == "trajectories":
                notes = details(a, b, r["over_rows"])
                bad += r["over_not_wrap"]
            flips = ", ".join(f"{k} {v}" for k, v in r["flips"].items()) or "none"
            traj = table == "trajectories"
            wrap = f"{r['over'] - r['over_not_wrap']} (of {r['wrap']})" if traj else "-"
            rest = f"{r['max_rel_not_wrap']:.1e}" if traj else "-"
            print(f"| {Path(cfg).stem} | {table} | {r['rows']} | {r['max_rel']:.1e} | {r['max_rel_col']} | "
                  f"{r['over']} | {wrap} | {rest} | {flips} | "
                  f"{walls['xla']:.0f} / {walls['multi-output']:.0f} |", flush=True)
        for n in notes:
            print(f"    {Path(cfg).stem}: {n}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
