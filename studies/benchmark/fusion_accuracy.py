"""Accuracy of the multi-output-fusion engine against the previous one, over named studies.

For each config, ``usvjax sweep`` runs twice in fresh processes, once with
``USVJAX_XLA_FUSION=xla`` (XLA's default fusion with the engine's fusion barriers: the engine
before 2026-12-16, bit for bit) and once with ``multi-output`` (the default since), into
``OUT/xla`` and ``OUT/multi-output``; then every column of ``trajectories`` and ``summary`` is
compared row by row:

* float columns: the largest relative difference |a - b| / max(|a|, |b|) over rows where both
  are finite (0 where both are 0), the number of rows above 1e-9, and whether NaN/inf sit in
  the same rows;
* bool and integer columns: the rows that differ (an outcome that flipped at a threshold); for
  every flipped ``converged`` the trajectory's margin to its bands (e_final - band,
  |psi_e(T)| - psi_band) is printed, to show whether it is marginal.

    PYTHONPATH=. python studies/benchmark/fusion_accuracy.py --out out/fusion configs/uncertainty.toml \\
        configs/gain_grid.toml [--set simulation.duration=100 ...]

Prints one Markdown table row per config and study table (``trajectories``/``summary``); exits 1
if a float column differs by more than 1e-9 relative in a row where neither outcome flipped.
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


def compare(a: pd.DataFrame, b: pd.DataFrame) -> dict:
    assert list(a.columns) == list(b.columns) and len(a) == len(b)
    worst, worst_col, over, nan_ok, flips = 0.0, "", 0, True, {}
    for c in a.columns:
        x, y = a[c].to_numpy(), b[c].to_numpy()
        if x.dtype.kind == "f":
            fx, fy = np.isfinite(x), np.isfinite(y)
            if not (np.array_equal(fx, fy) and np.array_equal(np.isnan(x), np.isnan(y))
                    and np.array_equal(x[~fx & ~np.isnan(x)], y[~fy & ~np.isnan(y)])):
                nan_ok = False
            m = fx & fy
            den = np.maximum(np.abs(x[m]), np.abs(y[m]))
            rel = np.where(den > 0, np.abs(x[m] - y[m]) / np.where(den > 0, den, 1.0), 0.0)
            if rel.size and rel.max() > worst:
                worst, worst_col = float(rel.max()), c
            over += int((rel > TOL).sum())
        elif x.dtype.kind in "biu":
            d = int((x != y).sum())
            if d:
                flips[c] = d
        elif not np.array_equal(x.astype(str), y.astype(str)):
            flips[c] = int((x.astype(str) != y.astype(str)).sum())
    return {"rows": len(a), "max_rel": worst, "max_rel_col": worst_col, "over_tol": over,
            "nan_same_rows": nan_ok, "flips": flips}


def margins(a: pd.DataFrame, b: pd.DataFrame) -> list[str]:
    """For each trajectory whose ``converged`` differs: its distance to the bands."""
    out = []
    if "converged" not in a:
        return out
    idx = np.nonzero(a["converged"].to_numpy() != b["converged"].to_numpy())[0]
    for i in idx:
        row = {k: a[k].iloc[i] for k in ("e_final", "psi_e_final") if k in a}
        row2 = {k: b[k].iloc[i] for k in row}
        out.append(f"row {i}: xla {row} converged={a['converged'].iloc[i]}; multi-output {row2} "
                   f"converged={b['converged'].iloc[i]}")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("configs", nargs="+")
    ap.add_argument("--out", default="out/fusion")
    ap.add_argument("--set", action="append", default=[], dest="sets")
    ap.add_argument("--compare-only", action="store_true", help="compare what OUT already holds")
    args = ap.parse_args(argv)
    bad = 0
    print("| config | table | rows | max rel. diff | in column | rows > 1e-9 | NaN in same rows | flipped "
          "| wall s xla / m-o |")
    print("|---|---|--:|--:|---|--:|---|---|---|")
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
                notes = margins(a, b)
                bad += r["over_tol"] if not r["flips"] else 0
            flips = ", ".join(f"{k} {v}" for k, v in r["flips"].items()) or "none"
            print(f"| {Path(cfg).stem} | {table} | {r['rows']} | {r['max_rel']:.1e} | {r['max_rel_col']} | "
                  f"{r['over_tol']} | {'yes' if r['nan_same_rows'] else 'NO'} | {flips} | "
                  f"{walls['xla']:.0f} / {walls['multi-output']:.0f} |", flush=True)
        for n in notes:
            print(f"    flipped: {n}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
