"""``usvjax falsify CONFIG``: search for the disturbance, plant and start that break a controller
(``[falsify]`` section, ``usvjax.falsify.run``); writes OUT/<study.name>/ falsify.parquet, worst.toml
and figures, and keeps each search in searches/ as it finishes (a re-run resumes)."""

from __future__ import annotations

import sys
from pathlib import Path

from .. import config as cfg
from ..falsify import OBJECTIVES, MissingExtra, SearchProgress, parse_section, run
from ..study import check_output_dir
from ._common import add_set_option, fmt


def add_parser(sub) -> None:
    p = sub.add_parser(
        "falsify", help="worst-case search (gradient, CMA-ES, random): falsify.parquet, worst.toml, figures "
        "(resumable per search)"
    )
    p.add_argument("config", help="TOML config with a [falsify] section (e.g. configs/worst_case.toml)")
    p.add_argument("--out", default="out", help="output root; results go to OUT/<study.name> (default: out)")
    p.add_argument("--fresh", action="store_true",
                   help="search everything again (default: reuse the searches a previous run finished)")
    add_set_option(p)
    p.set_defaults(func=main)


def main(args) -> int:
    resolved = cfg.load(args.config, args.overrides)
    spec = parse_section(resolved.sections.get("falsify", {}), resolved.values, resolved.fields)
    out = check_output_dir(Path(args.out) / resolved.values["study.name"])  # before any computation
    progress = SearchProgress(f"falsify {resolved.values['study.name']}", stream=sys.stderr)
    try:
        res = run(resolved, spec, out, source=args.config, progress=progress, fresh=args.fresh)
    except MissingExtra as exc:  # optax or cma not installed: refused before anything is searched
        print(f"usvjax: {exc}", file=sys.stderr)
        return 2
    worsts, w, first = res.worsts, res.worst, spec["objectives"][0]

    v = resolved.values
    print(
        f"falsify: T = {v['simulation.duration']:g} s, dt = {v['simulation.dt']:g} s, budget {spec['budget']} "
        f"simulations per search; band {spec['band']:g} m after {spec['settle_time']:g} s"
    )
    if res.reused:
        print(f"  reused {len(res.reused)} finished search(es) of an earlier run: {', '.join(res.reused)}")
    for objective, ws in worsts.items():
        unit = OBJECTIVES[objective][0]
        row = ", ".join(f"{x.method} {fmt(x.value)}{' (diverged)' if x.results['diverged'] else ''}" for x in ws)
        print(f"  {objective} [{unit}]: {row}")
    every = [x for ws in worsts.values() for x in ws]
    least = min(float(x.results["margin"]) for x in every)
    print(
        f"  smallest margin found {fmt(least)} m: {'the band is broken' if least < 0 else 'the band held'}; "
        f"any divergence: {any(bool(x.results['diverged']) for x in every)}"
    )
    print(
        f"  worst.toml: {w.method}, {first} = {w.value!r} (e_final {float(w.results['e_final'])!r}); "
        f"re-run it with usvjax simulate {out / 'worst.toml'}"
    )
    return 0
