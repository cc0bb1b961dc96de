"""Probe (h): the fused engine against the XLA engine over the named studies (issue 23, item 2).

For each config (default: every ``usvjax/configs/*.toml``) the study is expanded as ``usvjax
sweep`` would (``build_study`` with the given ``--set`` overrides; the config's own horizon: a
few rows cost little beside the compiles) and, for each of its variants (at most
``--variants``, spread over the list; ``all`` for every one), the first ``--rows`` trajectories
of that variant run through ``usvjax.batch.run`` twice: the XLA engine (the default) and
``simulation.engine = "fused"`` (the generated kernel, its default polynomial sin/cos/atan2),
with the ``Statistics`` observer and the config's own requirements. Every statistic column is
compared row by row, classified as ``fusion_accuracy.py`` does: converged under both engines
and never at the +-pi heading wrap of eq. (3) (where the controller works: these must agree to
``TOL`` = 1e-12 relative), at the wrap (|psi_e| >= 3 rad, where the law jumps), and not
converged. Where a row differs by more than ``TOL``, the kernel is run once more with
libm's sin/cos/atan2 (``USVJAX_FUSED_FAST_TRIG=0``, the functions XLA calls): that column shows
whether the difference is the translation's or the polynomials' last bits carried by the closed
loop. A fused run that fell back to XLA (its one line names the primitive) is reported as such,
not as agreement.

    PYTHONPATH=. python benchmarks/probes/fused_agreement.py [configs...] [--rows 8] [--variants 2]
        [--set KEY=VALUE ...] [--markdown out.md]

Exit status 1 if a converged trajectory off the wrap differs by more than TOL with libm's trig.

One-off measurement: run 2026-12-24 22:28-23:40 UTC over every named config (the table is in
docs/explanation/fused-engine.md, "Agreement over the named studies"); not smoke-tested
(tests/test_bench_probes.py): it compiles a fused kernel per config and variant, ~35-140 s each.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import io
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("USVJAX_FUSED_QUIET", "0")
from usvjax.runtime import configure  # noqa: E402

configure()
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(__file__))
from fusion_accuracy import WRAP, _rel  # noqa: E402

from usvjax import config as cfg  # noqa: E402
from usvjax.batch import run  # noqa: E402
from usvjax.metrics import Statistics  # noqa: E402
from usvjax.study import build_study  # noqa: E402

TOL = 1e-12
CONFIGS = Path(__file__).resolve().parents[2] / "usvjax" / "configs"


def _pick(n: int, want: str) -> list[int]:
    if want == "all" or n <= int(want):
        return list(range(n))
    k = int(want)
    return sorted({round(i * (n - 1) / (k - 1)) for i in range(k)}) if k > 1 else [0]


def compare(a: dict, b: dict) -> dict:
    """Largest relative difference per class of trajectory, and flipped bool/int columns."""
    n = len(next(iter(a.values())))
    worst = np.zeros(n)
    worst_col = np.full(n, "", dtype=object)
    flips = {}
    for c in a:
        x, y = np.asarray(a[c]), np.asarray(b[c])
        if x.dtype.kind == "f":
            d = _rel(x.astype(float), y.astype(float))
            worst_col = np.where(d > worst, c, worst_col)
            worst = np.maximum(worst, d)
        elif (x != y).any():
            flips[c] = int((x != y).sum())
    wrap = (np.asarray(a["psi_e_max"]) >= WRAP) | (np.asarray(b["psi_e_max"]) >= WRAP)
    conv = np.asarray(a["converged"]).astype(bool) & np.asarray(b["converged"]).astype(bool)
    good = conv & ~wrap
    other = ~good & ~wrap

    def cls(m):
        return int(m.sum()), float(worst[m].max(initial=0.0))

    col = str(worst_col[good][int(np.argmax(worst[good]))]) if good.any() and worst[good].max() > 0 else "-"
    return {"rows": n, "good": cls(good), "wrap": cls(wrap), "other": cls(other), "flips": flips, "col": col}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("configs", nargs="*")
    ap.add_argument("--rows", type=int, default=8)
    ap.add_argument("--variants", default="2")
    ap.add_argument("--set", action="append", dest="sets", default=None)
    ap.add_argument("--markdown", default=None)
    args = ap.parse_args(argv)
    sets = args.sets or []
    paths = [Path(p) for p in args.configs] or sorted(CONFIGS.glob("*.toml"))
    lines = [
        f"rows: the first {args.rows} trajectories of each variant; overrides: {' '.join(sets) or 'none'}",
        "",
        "| config | variant | rows | converged, off the wrap: rows, max rel. diff (column) | the same with libm "
        "trig | at the wrap: rows, max rel. | not converged: rows, max rel. | flipped | engine | s |",
        "|---|---|--:|---|---|---|---|---|---|--:|",
    ]
    print("\n".join(lines), flush=True)
    bad = 0
    for path in paths:
        try:
            study = build_study(cfg.apply_overrides(cfg.load_raw(path), sets))
        except Exception as exc:  # a config sweep cannot expand (reported, not hidden)
            row = f"| {path.stem} | - | - | - | - | - | - | not a sweep: {str(exc)[:60]} | - |"
            print(row, flush=True)
            lines.append(row)
            continue
        for v in _pick(study.n_variants, args.variants):
            t0 = time.perf_counter()
            lo = v * study.per_variant
            idx = np.arange(lo, lo + min(args.rows, study.per_variant))
            idx = np.concatenate([idx, idx[-1:]]) if idx.size == 1 else idx
            params = study.params(idx)
            xla = dataclasses.replace(study.structure(v), engine="xla")
            observer = Statistics(cfg.build_requirements(study.resolved), saturation=cfg.uses_thrusters(study.resolved))
            ref, _ = run(xla, params, observer)
            err = io.StringIO()
            with contextlib.redirect_stderr(err):
                got, _ = run(dataclasses.replace(xla, engine="fused"), params, observer)
            fell = [ln for ln in err.getvalue().splitlines() if "fused engine cannot" in ln]
            engine = "fused" if not fell else "xla (" + fell[0].split("(", 1)[1].split(")")[0] + ")"
            r = compare(ref, got)
            control = "-"
            if not fell and max(r[k][1] for k in ("good", "wrap", "other")) > TOL:  # libm's sin/cos/atan2
                os.environ["USVJAX_FUSED_FAST_TRIG"] = "0"
                try:
                    exact, _ = run(dataclasses.replace(xla, engine="fused"), params, observer)
                finally:
                    os.environ.pop("USVJAX_FUSED_FAST_TRIG")
                c = compare(ref, exact)
                control = f"{c['good'][1]:.1e}, all rows {max(c[k][1] for k in ('good', 'wrap', 'other')):.1e}"
                bad += int(c["good"][1] > TOL)
            label = ", ".join(f"{k}={val}" for k, val in study.variants[v].assignment) or "-"
            flips = ", ".join(f"{k} {n}" for k, n in r["flips"].items()) or "none"
            row = (
                f"| {path.stem} | {label} | {r['rows']} | {r['good'][0]}, {r['good'][1]:.1e} ({r['col']}) | "
                f"{control} | "
                f"{r['wrap'][0]}, {r['wrap'][1]:.1e} | {r['other'][0]}, {r['other'][1]:.1e} | {flips} | "
                f"{engine} | {time.perf_counter() - t0:.0f} |"
            )
            print(row, flush=True)
            lines.append(row)
    if args.markdown:
        Path(args.markdown).write_text("\n".join(lines) + "\n")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
