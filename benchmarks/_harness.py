"""The benchmark harness: check the baselines against usvjax, time every implementation in
fresh worker processes, and print the ratio table (``usvjax bench``)."""

from __future__ import annotations

import dataclasses
import datetime as _dt
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ._measure import IMPLEMENTATIONS, availability, per_row, run_spec
from ._problem import BenchProblem
from ._usvjax import recording_consistency, usvjax_reference

CHECKOUT = Path(__file__).resolve().parent.parent  # the folder holding benchmarks/ (and usvjax/ in a checkout)

BASELINES = ("numba-tuned", "numba-plain", "numpy", "diffrax")


@dataclasses.dataclass(frozen=True)
class Settings:
    """What to measure.

    batches: ((B, T), ...) the ratio-table configurations (batch size, duration [s]).
    scaling_batch, scaling_durations: usvjax alone at one batch size for several durations
        (time should grow linearly with duration, memory not at all); empty to skip.
    impls: implementations to run (usvjax first).
    isolate: ``config`` = a fresh worker process per (implementation, configuration),
        ``implementation`` = one fresh process per implementation (configurations in the order
        given), ``none`` = all in this process (tests; memory figures then mean little).
    check_batch, check_duration, tol: the correctness check (usvjax's own disturbance fed to
        each baseline; e_final and e_rms must agree within ``tol``) run before any timing; a
        baseline that takes per-row parameters is also checked on rows with distinct gains,
        nominal model and plant factors (``BenchProblem.rows = "varied"``).
    min_time, max_reps: each configuration is run until ``min_time`` s have been spent or
        ``max_reps`` runs made; the fastest run counts.
    step_caps: ((implementation, max trajectory-steps), ...): a slow baseline's timed run is
        shortened to at most that many B x steps (same B, fewer steps; fixed-step time is linear
        in the number of steps); the report marks such rates with ``*`` and gives the duration.
    baseline_budget: seconds one timed run of a baseline may take (None or inf: no limit). Each
        baseline configuration starts with a short pilot run (same B, ``_measure.PILOT_STEPS``
        steps); when B x steps / the pilot's rate exceeds the budget, the timed run is shortened
        to fit it (``_measure.budgeted``) and marked like a step cap, so that one run of the full
        table prints every baseline's rate. usvjax's own rows are never shortened.
    """

    batches: tuple[tuple[int, float], ...] = ((1, 20.0), (100, 20.0), (1000, 20.0))
    scaling_batch: int = 100
    scaling_durations: tuple[float, ...] = (10.0, 20.0, 40.0)
    # the fused rows: only when --impls names them
    impls: tuple[str, ...] = tuple(i for i in IMPLEMENTATIONS if not i.startswith("usvjax-fused"))
    dt: float = 0.01
    seed: int = 0
    isolate: str = "implementation"
    check_batch: int = 3
    check_duration: float = 20.0
    tol: float = 1e-9
    min_time: float = 1.0
    max_reps: int = 3
    step_caps: tuple[tuple[str, float], ...] = (("diffrax", 2.0e7),)
    baseline_budget: float | None = 60.0


# the sea row: full table only; the fused rows: only when --impls names them
QUICK = Settings(impls=tuple(i for i in IMPLEMENTATIONS if i != "usvjax-env" and not i.startswith("usvjax-fused")))
FULL = Settings(
    batches=((1, 60.0), (100, 60.0), (1000, 60.0), (10000, 60.0)),
    scaling_batch=100,
    scaling_durations=(75.0, 150.0, 300.0, 600.0),
    isolate="config",
    max_reps=3,
)


def machine() -> dict:
    """Facts about where the numbers were taken."""
    model = platform.processor()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    usable: int | None  # os.cpu_count() may not know
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        usable = os.cpu_count()
    vers: dict[str, str | None] = {"python": platform.python_version(), "numpy": np.__version__}
    for lib in ("jax", "numba", "diffrax", "equinox"):
        try:
            vers[lib] = __import__(lib).__version__
        except ImportError:
            vers[lib] = None
    return {
        "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "cpu": model,
        "nproc": usable,
        "cpu_count": os.cpu_count(),
        "platform": platform.platform(),
        "loadavg_start": os.getloadavg() if hasattr(os, "getloadavg") else None,
        "versions": vers,
        "xla_flags": os.environ.get("XLA_FLAGS", ""),
    }


def _run_worker(spec: dict, isolate: bool) -> dict:
    if not isolate:
        return run_spec(spec)
    with tempfile.TemporaryDirectory() as d:
        sp, op = Path(d) / "spec.json", Path(d) / "out.json"
        sp.write_text(json.dumps(spec))
        env = dict(os.environ)
        # the worker imports this folder as the package ``benchmarks``: the checkout root goes first on its path
        env["PYTHONPATH"] = os.pathsep.join(p for p in (str(CHECKOUT), env.get("PYTHONPATH", "")) if p)
        if spec["impl"] == "diffrax":
            env.setdefault("EQX_ON_ERROR", "nan")
        proc = subprocess.run(
            [sys.executable, "-m", "benchmarks._worker", str(sp), str(op)], env=env, capture_output=True, text=True
        )
        if proc.returncode != 0 or not op.exists():
            tail = (proc.stderr or "")[-2000:]
            return {
                "impl": spec["impl"],
                "skipped": None,
                "check": None,
                "results": [],
                "error": f"worker exited {proc.returncode}: {tail}",
            }
        return json.loads(op.read_text())


def run_benchmark(settings: Settings = QUICK, log: Callable[[str], None] | None = None) -> dict:
    """Run the whole benchmark; returns a JSON-able dict (see ``format_report``)."""
    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    t_start = time.perf_counter()
    out: dict[str, Any] = {
        "machine": machine(),
        "settings": dataclasses.asdict(settings),
        "skipped": {},
        "check": {},
        "results": [],
        "scaling": [],
        "errors": {},
    }
    impls = [i for i in settings.impls if i in IMPLEMENTATIONS]
    for name in impls:
        msg = availability(name)
        if msg:
            out["skipped"][name] = msg
            log(f"skipping {name}: {msg}")
    runnable = [i for i in impls if i not in out["skipped"]]

    with tempfile.TemporaryDirectory() as tmp:
        check: dict[str, Any] | None = None
        if any(i in BASELINES for i in runnable):
            cp = BenchProblem(settings.check_batch, settings.check_duration, settings.dt, settings.seed)
            log(f"check: usvjax at B = {cp.batch}, T = {cp.duration:g} s (reference for the baselines)")
            noise, ref = usvjax_reference(cp)
            out["usvjax_record_vs_plain_e_final"] = recording_consistency(cp, ref)
            if out["usvjax_record_vs_plain_e_final"] > settings.tol:
                log(
                    "WARNING: usvjax's recorded run differs from its unrecorded run by "
                    f"{out['usvjax_record_vs_plain_e_final']:.2e} in e_final"
                )
            path = Path(tmp) / "check.npz"
            np.savez(path, noise=noise, e_final=ref["e_final"], e_rms=ref["e_rms"])
            check = {"batch": cp.batch, "duration": cp.duration, "tol": settings.tol, "path": str(path)}
            if any(per_row(i) for i in runnable if i in BASELINES):
                cv = dataclasses.replace(cp, rows="varied")
                log(f"check: usvjax at B = {cv.batch}, T = {cv.duration:g} s on varied rows (gains, plant)")
                noise_v, ref_v = usvjax_reference(cv)
                path_v = Path(tmp) / "check_varied.npz"
                np.savez(path_v, noise=noise_v, e_final=ref_v["e_final"], e_rms=ref_v["e_rms"])
                check["path_varied"] = str(path_v)

        configs = [{"batch": int(b), "duration": float(T), "part": "table"} for b, T in settings.batches]
        scaling = [
            {"batch": settings.scaling_batch, "duration": float(T), "part": "scaling"}
            for T in settings.scaling_durations
        ]
        caps = dict(settings.step_caps)
        for name in runnable:
            todo = [_capped(c, caps.get(name), settings.dt) for c in configs]
            if name == "usvjax":
                have = {(c["batch"], c["duration"]) for c in configs}
                todo += [c for c in scaling if (c["batch"], c["duration"]) not in have]
            base = {
                "impl": name,
                "dt": settings.dt,
                "seed": settings.seed,
                "check": check,
                "min_time": settings.min_time,
                "max_reps": settings.max_reps,
                "budget": settings.baseline_budget if name in BASELINES else None,
            }
            groups = [[c] for c in todo] if settings.isolate == "config" else [todo]
            for gi, group in enumerate(groups):
                spec = dict(base, configs=group, check=check if gi == 0 else None)
                log(f"{name}: " + ", ".join(f"B={c['batch']} T={c['duration']:g}s" for c in group))
                res = _run_worker(spec, settings.isolate != "none")
                if res.get("error"):
                    out["errors"][name] = res["error"]
                    log(f"{name}: {res['error']}")
                    break
                if res.get("skipped"):
                    out["skipped"][name] = res["skipped"]
                    break
                if res.get("check") is not None:
                    out["check"][name] = res["check"]
                    c = res["check"]
                    log(
                        f"{name}: check {'passed' if c['passed'] else 'FAILED'} "
                        f"(max |diff| e_final {c.get('max_abs_diff_e_final', float('nan')):.2e}, "
                        f"e_rms {c.get('max_abs_diff_e_rms', float('nan')):.2e}"
                        + (", default and varied rows)" if "varied_rows" in c else ")")
                    )
                    if not c["passed"]:
                        break
                for r in res["results"]:
                    log(
                        f"  {name} B={r['batch']} T={r['duration']:g}s: {r['rate'] / 1e6:.3f} M steps/s, "
                        f"compile {r['compile_s']:.1f} s, run peak {r['run_peak_rss_mb']:.0f} MB"
                    )
                    out["results"].append(r)
    scal = {(r["batch"], r["duration"]): r for r in out["results"] if r["impl"] == "usvjax"}
    out["scaling"] = [
        scal[(settings.scaling_batch, float(T))]
        for T in settings.scaling_durations
        if (settings.scaling_batch, float(T)) in scal
    ]
    out["machine"]["loadavg_end"] = os.getloadavg() if hasattr(os, "getloadavg") else None
    out["total_s"] = time.perf_counter() - t_start
    return out


def _capped(config: dict, cap: float | None, dt: float) -> dict:
    """``config`` with its duration shortened so B x steps <= cap (the table keeps its T)."""
    steps = int(round(config["duration"] / dt))
    if cap is None or config["batch"] * steps <= cap:
        return config
    short = max(1, int(cap // config["batch"])) * dt
    return dict(config, duration=short, table_duration=config["duration"])


# -------------------------------------------------------------------------------------- report
def _rate(x):
    return f"{x / 1e6:.3f}" if x else "-"


def format_report(result: dict) -> str:
    """The ratio table, the baselines' own rates, batch and duration scaling, as text."""
    m, s = result["machine"], result["settings"]
    by = {(r["impl"], r["batch"], r.get("table_duration", r["duration"])): r for r in result["results"]}
    lines = [
        f"usvjax bench  {m['date']}  {m['cpu']}, {m['nproc']} usable cores, load average "
        f"{_fmt_load(m.get('loadavg_start'))} -> {_fmt_load(m.get('loadavg_end'))}",
        f"closed loop of the paper at default options, dt = {s['dt']:g} s, uniform disturbance per "
        "step, float64; rates in M trajectory-steps/s (B x steps / wall s, compile excluded)",
        "ratio = usvjax rate / baseline rate (< 1: the baseline is faster), all computing e_final and e_rms "
        "in the loop; 'full-stats' = usvjax with every study statistic and V6* each step. Noise in the timed "
        "runs: each draws its own (usvjax: its engine's Threefry; numba-tuned: SplitMix64 hash of (row key, "
        "step, axis); numba-plain: np.random.uniform in the prange; numpy: Generator.uniform; diffrax: "
        "jax.random fold_in(key_i, k)).",
        "",
    ]
    head = (
        ["B", "T s", "usvjax M/s", "compile s", "peak MB"]
        + [f"x {b}" for b in BASELINES]
        + ["full-stats M/s", "sea-on M/s", "sea-on / usvjax"]
    )
    rows = []
    for b, T in s["batches"]:
        u = by.get(("usvjax", b, float(T)))
        row = [str(b), f"{T:g}"]
        if u is None:
            rows.append(row + ["-"] * (6 + len(BASELINES)))
            continue
        row += [_rate(u["rate"]), f"{u['compile_s']:.1f}", f"{u['run_peak_rss_mb']:.0f}"]
        for base in BASELINES:
            r = by.get((base, b, float(T)))
            row.append(f"{u['rate'] / r['rate']:.3g}{_star(r)}" if r else _why(result, base))
        row.append(_rate(u.get("rate_full")))
        e = by.get(("usvjax-env", b, float(T)))
        row += [_rate(e["rate"]), f"{e['rate'] / u['rate']:.3g}"] if e else ["-", "-"]
        rows.append(row)
    lines += _table(head, rows)
    if any(r["impl"] == "usvjax-env" for r in result["results"]):
        lines.append(
            "sea-on = usvjax-env: the same engine and path with a constant 0.3 m/s current, 8 m/s wind "
            "with Davenport gusts and JONSWAP waves of sea-state code 2 (benchmarks._usvjax.ENV_NUMBERS)"
        )
    for b, T in s["batches"]:  # the same sea on the fused engine, when both fused rows ran
        f, fe = by.get(("usvjax-fused", b, float(T))), by.get(("usvjax-fused-env", b, float(T)))
        if f and fe:
            lines.append(
                f"fused sea-on / usvjax-fused at B = {b}, T = {T:g} s: {fe['rate'] / f['rate']:.3g} "
                f"({_rate(fe['rate'])} against {_rate(f['rate'])} M/s)"
            )
    lines += [
        "",
        "every implementation's own rate (M trajectory-steps/s), compile or cache-load s, run peak "
        "RSS (MB) and CPU/wall (cores busy; < usable cores: lost to other processes):",
    ]
    head2 = ["B", "T s", "impl", "M/s", "compile s", "peak MB", "cpu/wall"]
    rows2 = []
    for b, T in s["batches"]:
        for i in IMPLEMENTATIONS:
            r = by.get((i, b, float(T)))
            if r is None:
                continue
            cw = f"{r['cpu_s'] / r['wall_s']:.2f}" if r.get("cpu_s") else "-"
            rows2.append(
                [
                    str(b),
                    f"{T:g}",
                    i,
                    _rate(r["rate"]) + _star(r),
                    f"{r['compile_s']:.1f}",
                    f"{r['run_peak_rss_mb']:.0f}",
                    cw,
                ]
            )
    lines += _table(head2, rows2)
    capped = [r for r in result["results"] if "table_duration" in r]
    for r in capped:
        why = "B x steps capped"
        if r.get("budget_capped"):
            at = r.get("estimated_duration", r["table_duration"])
            why = (
                "" if at == r["table_duration"] else f"B x steps capped to T = {at:g} s, then "
            ) + f"estimated {r['estimated_s']:.0f} s at the pilot's rate > budget {r['budget_s']:g} s"
        lines.append(
            f"  * {r['impl']} at B = {r['batch']}: timed over T = {r['duration']:g} s instead of "
            f"{r['table_duration']:g} s ({why}; fixed steps: time is linear in steps)"
        )
    lines += ["", "growth with batch size (ns per trajectory-step; wall s of one run):"]
    head3 = ["B", "T s"] + [f"{i} ns" for i in IMPLEMENTATIONS] + [f"{i} s" for i in IMPLEMENTATIONS]
    rows3 = []
    for b, T in s["batches"]:
        rs = [by.get((i, b, float(T))) for i in IMPLEMENTATIONS]
        rows3.append(
            [str(b), f"{T:g}"]
            + [f"{1e9 / r['rate']:.3g}{_star(r)}" if r else "-" for r in rs]
            + [f"{r['wall_s']:.3g}" if r else "-" for r in rs]
        )
    lines += _table(head3, rows3)
    sc = result.get("scaling") or []
    if sc:
        t0, w0 = sc[0]["duration"], sc[0]["wall_s"]
        lines += [
            "",
            f"growth with duration, usvjax at B = {s['scaling_batch']} (linear time: wall ratio = "
            "duration ratio; memory should stay flat):",
        ]
        head4 = ["T s", "steps", "wall s", "T/T0", "wall/wall0", "M/s", "compile s", "run peak MB"]
        rows4 = [
            [
                f"{r['duration']:g}",
                str(r["steps"]),
                f"{r['wall_s']:.3g}",
                f"{r['duration'] / t0:.2f}",
                f"{r['wall_s'] / w0:.2f}",
                _rate(r["rate"]),
                f"{r['compile_s']:.1f}",
                f"{r['run_peak_rss_mb']:.0f}",
            ]
            for r in sc
        ]
        lines += _table(head4, rows4)
    if result.get("check"):
        lines += ["", "correctness check (usvjax's disturbance fed to each baseline, before any timing):"]
        for name, c in result["check"].items():
            d = ", ".join(f"{k[13:]} {v:.1e}" for k, v in c.items() if k.startswith("max_abs_diff_"))
            rows_note = " (default rows and rows with distinct gains/plant factors)" if "varied_rows" in c else ""
            lines.append(
                f"  {name}: B = {c['batch']}, T = {c['duration']:g} s, max |diff| {d}{rows_note} "
                f"(tol {c['tol']:g}): {'passed' if c['passed'] else 'FAILED'}"
            )
    rc = result.get("usvjax_record_vs_plain_e_final")
    if rc is not None:
        lines.append(
            f"  usvjax recorded vs unrecorded run, max |diff| e_final {rc:.1e}"
            + ("  <-- WARNING: recording changes the run" if rc > s["tol"] else "")
        )
    for name, msg in result.get("skipped", {}).items():
        lines.append(f"  skipped {name}: {msg}")
    for name, msg in result.get("errors", {}).items():
        lines.append(f"  error in {name}: {msg.splitlines()[-1] if msg else ''}")
    if "total_s" in result:
        lines.append(f"total {result['total_s']:.0f} s (isolation: {s['isolate']})")
    return "\n".join(lines)


def _star(r):
    return "*" if r is not None and "table_duration" in r else ""


def _why(result, base):
    if base in result.get("skipped", {}):
        return "skipped"
    c = result.get("check", {}).get(base)
    if c is not None and not c["passed"]:
        return "WRONG"
    return "-"


def _fmt_load(x):
    return "?" if not x else "/".join(f"{v:.2f}" for v in x)


def _table(head, rows):
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(head)]
    fmt = "  ".join(f"{{:>{w}}}" for w in widths)
    return [fmt.format(*head), fmt.format(*("-" * w for w in widths))] + [fmt.format(*r) for r in rows]
