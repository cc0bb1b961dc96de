"""``usvjax bench``: throughput of the closed loop against Numba (tuned and plain), NumPy and diffrax.

The harness and the baseline kernels are not part of the package: they live in the source checkout's
``benchmarks/`` folder (a top-level package that is not in the wheel). This verb parses the options,
imports ``benchmarks`` from the checkout this usvjax was imported from (an editable install) or from the
current folder, and prints the report; without a checkout it exits 2 saying where the benchmark lives.
"""

from __future__ import annotations

import importlib
import json
import sys
from pathlib import Path
from types import ModuleType

from ..errors import UsageError

NOT_INSTALLED = (
    "bench: the benchmark is not part of the installed package; it lives in the source checkout's benchmarks/ "
    "folder: run `usvjax bench` (or `python -m benchmarks`) in a checkout installed with pip install -e '.[bench]'"
)


def checkout_roots() -> list[Path]:
    """Where a checkout's ``benchmarks/`` is looked for: the folder above this usvjax (an editable
    install or ``PYTHONPATH=.``), then the current folder."""
    here = Path(__file__).resolve().parents[2]  # usvjax/cli/_bench.py -> the folder holding usvjax/
    return list(dict.fromkeys([here, Path.cwd().resolve()]))


def harness(roots: list[Path] | None = None) -> ModuleType:
    """The ``benchmarks`` package of a checkout (its folder put first on ``sys.path``); ``UsageError``
    when none of ``roots`` (default ``checkout_roots()``) holds one."""
    for root in checkout_roots() if roots is None else roots:
        if (root / "benchmarks" / "_harness.py").is_file():
            if str(root) not in sys.path:
                sys.path.insert(0, str(root))
            loaded = sys.modules.get("benchmarks")
            if loaded is not None and Path(loaded.__file__ or "").resolve().parent != root / "benchmarks":
                continue  # another folder's ``benchmarks`` is already imported
            return importlib.import_module("benchmarks")
    raise UsageError(NOT_INSTALLED)


def add_parser(sub) -> None:
    p = sub.add_parser(
        "bench",
        help="trajectory-steps/s, compile time and memory vs Numba (tuned, plain), NumPy, diffrax "
        "(in a source checkout: benchmarks/)",
        description="Benchmark the paper's closed loop (default options, dt = 0.01 s, uniform "
        "disturbance per step, in-scan statistics). Without --quick: the full table "
        "(B = 1 .. 10 000 at T = 60 s, duration sweep 75 .. 600 s at B = 100). The usvjax-env row is "
        "usvjax with a 0.3 m/s current, 8 m/s gusty wind and sea-state-2 waves on. A baseline whose run "
        "would exceed --baseline-budget is timed on a shorter horizon (marked '*'). The harness is the source "
        "checkout's benchmarks/ folder, not part of the installed package.",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="B = 1, 100, 1000 at T = 20 s, duration sweep 10/20/40 s at B = 100 (< 2 min); without "
        "the usvjax-env row unless --impls names it",
    )
    p.add_argument(
        "--batches",
        default=None,
        metavar="B[:T],...",
        help="batch sizes, each optionally with its own duration, e.g. 1,100,1000,100000:10",
    )
    p.add_argument("--duration", type=float, default=None, help="duration [s] for batches without one")
    p.add_argument(
        "--durations", default=None, metavar="T,...", help="duration sweep [s] for usvjax (empty string: none)"
    )
    p.add_argument("--scaling-batch", type=int, default=None, help="batch size of the duration sweep")
    p.add_argument(
        "--impls",
        default=None,
        metavar="NAME,...",
        help="subset of usvjax,numba-tuned,numba-plain,numpy,diffrax,usvjax-env,usvjax-fused,usvjax-fused-env "
        "(default: all but the fused rows; usvjax-env = usvjax with current, wind and waves on; usvjax-fused = "
        'usvjax\'s closed loop on the fused engine, simulation.engine = "fused"; usvjax-fused-env: it with the sea on)',
    )
    p.add_argument(
        "--isolate",
        choices=("config", "implementation", "none"),
        default=None,
        help="fresh process per configuration (full default), per implementation (--quick default), or none",
    )
    p.add_argument(
        "--baseline-budget",
        type=float,
        default=None,
        metavar="SECONDS",
        help="longest one timed run of a baseline may take (default 60; inf: no limit). A short "
        "pilot run (same B, 100 steps) estimates it; a baseline over budget is timed on a "
        "shorter horizon T' that fits, its rate marked '*' with T' (rates per "
        "trajectory-step do not depend on T: fixed-step time is linear in the steps)",
    )
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--json", default=None, metavar="PATH", help="also write all results as JSON")
    p.set_defaults(func=main)


def main(args) -> int:
    bench = harness()
    settings = bench.make_settings(
        args.quick,
        args.batches,
        args.duration,
        args.durations,
        args.scaling_batch,
        args.impls,
        args.isolate,
        args.seed,
        args.baseline_budget,
    )
    result = bench.run_benchmark(settings)
    print(bench.format_report(result))
    if args.json:
        path = Path(args.json)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(result, indent=1, default=float))
    failed = any(not c["passed"] for c in result["check"].values()) or bool(result["errors"])
    return 1 if failed else 0
