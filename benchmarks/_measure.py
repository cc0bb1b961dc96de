"""Measuring one implementation: correctness check, compile, timed runs, resident memory.

``run_spec`` is what a worker process executes (``python -m benchmarks._worker``); it can
also run in-process (tests).
"""

from __future__ import annotations

import importlib
import os
import resource
import threading
import time

import numpy as np

from ._problem import BenchProblem

IMPLEMENTATIONS = (
    "usvjax",
    "numba-tuned",
    "numba-plain",
    "numpy",
    "diffrax",
    "usvjax-env",
    "usvjax-fused",
    "usvjax-fused-env",
)
# usvjax's own engines (the CLI's process set-up)
ENGINES = ("usvjax", "usvjax_full", "usvjax-env", "usvjax-fused", "usvjax-fused-env")
_MODULES = {
    "usvjax": "._usvjax",
    "usvjax_full": "._usvjax",
    "usvjax-env": "._usvjax",
    "usvjax-fused": "._fused",
    "usvjax-fused-env": "._fused",
    "numba-tuned": "._tuned",
    "numba-plain": "._numba",
    "numpy": "._numpy",
    "diffrax": "._diffrax",
}


def per_row(name: str) -> bool:
    """Whether ``name`` takes per-row parameters (then it is also checked on varied rows)."""
    return bool(getattr(module(name), "PER_ROW", False))


def module(name: str):
    return importlib.import_module(_MODULES[name], __package__)


def availability(name: str) -> str | None:
    """None when ``name`` can run, else the message saying why not (missing library)."""
    try:
        return module(name).available()
    except ImportError as exc:  # pragma: no cover - a broken install
        return f"{name}: {exc}"


# ------------------------------------------------------------------------------------- memory
_PAGE = os.sysconf("SC_PAGE_SIZE") if hasattr(os, "sysconf") else 4096


def rss_mb() -> float | None:
    """Current resident set size [MB] (``/proc/self/statm``, else psutil, else None)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * _PAGE / 2**20
    except OSError:
        try:
            import psutil

            return psutil.Process().memory_info().rss / 2**20
        except ImportError:
            return None


def max_rss_mb() -> float:
    """Peak resident set size of this process so far [MB] (``getrusage``; KiB on Linux)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


class RssSampler:
    """Samples the current RSS every ``interval`` s in a thread; ``peak`` is the largest seen."""

    def __init__(self, interval: float = 0.005):
        self.interval, self.peak = interval, rss_mb() or 0.0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def _loop(self):
        while not self._stop.is_set():
            self.peak = max(self.peak, rss_mb() or 0.0)
            self._stop.wait(self.interval)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        self.peak = max(self.peak, rss_mb() or 0.0)


# ------------------------------------------------------------------------------------- runners
def _runner(name: str, problem: BenchProblem, noise=None):
    """(compile_seconds, run) for one implementation and problem; ``run()`` returns results
    as NumPy arrays and includes everything up to the results being available."""
    mod = module(name)
    t0 = time.perf_counter()
    if name in ENGINES:
        import jax

        compiled, params, B = mod.compile(problem, full=name == "usvjax_full", env=name.endswith("-env"))
        compile_s = time.perf_counter() - t0

        def run():
            res, _ = compiled(params)
            res = jax.block_until_ready(res)
            return {k: np.asarray(v)[:B] for k, v in res.items()}

    elif name == "diffrax":
        compiled, args = mod.compile(problem, noise)
        compile_s = time.perf_counter() - t0

        def run():
            return {"e_final": np.asarray(compiled(*args))}

    else:
        mod.prepare(problem)  # numba: compile (or cache load) + warm-up on a tiny batch
        # numba compiles once per process: report that first compile, not a later warm-up
        compile_s = getattr(mod, "compile_seconds", None) or time.perf_counter() - t0

        def run():
            return mod.simulate(problem, noise=noise, seed=problem.seed)

    return compile_s, run


def check(name: str, problem: BenchProblem, noise: np.ndarray, reference: dict, tol: float) -> dict:
    """Run ``name`` on ``problem`` with usvjax's disturbance ``noise`` and compare its
    statistics with usvjax's ``reference`` (absolute difference of e_final, and e_rms when the
    baseline computes it). Same arithmetic, so agreement is to rounding."""
    compile_s, run = _runner(name, problem, None if name == "usvjax" else noise)
    res = run()
    out = {
        "batch": problem.batch,
        "duration": problem.duration,
        "rows": problem.rows,
        "tol": tol,
        "compile_s": compile_s,
    }
    ok = True
    for stat in ("e_final", "e_rms"):
        if stat in res and stat in reference:
            diff = float(np.max(np.abs(np.asarray(res[stat]) - np.asarray(reference[stat]))))
            out[f"max_abs_diff_{stat}"] = diff
            ok = ok and bool(np.isfinite(diff) and diff <= tol)
    out["passed"] = ok
    return out


def time_config(name: str, problem: BenchProblem, min_time: float = 1.0, max_reps: int = 3) -> dict:
    """Compile, then time ``run`` (repeated while the total is under ``min_time`` s, at most
    ``max_reps`` times; the fastest counts). Memory: RSS sampled during the timed runs, the
    process's ``ru_maxrss`` after them, and the RSS just before them. ``cpu_s`` is the process
    CPU time of the counted run (all threads; on a shared machine cpu_s / wall_s < cores shows
    time lost to other processes)."""
    compile_s, run = _runner(name, problem)
    rss_before = rss_mb()
    walls, cpus = [], []
    with RssSampler() as sampler:
        while True:
            t0, c0 = time.perf_counter(), time.process_time()
            res = run()
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
            if len(walls) >= max_reps or sum(walls) >= min_time:
                break
    wall = min(walls)
    cpu = cpus[walls.index(wall)]  # process CPU time of the counted run (all threads)
    e = np.asarray(res["e_final"])
    return {
        "impl": name,
        "batch": problem.batch,
        "duration": problem.duration,
        "dt": problem.dt,
        "steps": problem.n_steps,
        "trajectory_steps": problem.trajectory_steps,
        "wall_s": wall,
        "walls_s": walls,
        "rate": problem.trajectory_steps / wall,
        "compile_s": compile_s,
        "rss_before_mb": rss_before,
        "run_peak_rss_mb": sampler.peak,
        "process_peak_rss_mb": max_rss_mb(),
        "e_final_median": float(np.median(e)),
        "cpu_s": cpu,
        "e_final_finite": bool(np.all(np.isfinite(e))),
    }


def _check_from_file(name: str, ck: dict, spec: dict, path: str, rows: str) -> dict:
    data = np.load(path)
    prob = BenchProblem(batch=ck["batch"], duration=ck["duration"], dt=spec["dt"], seed=spec["seed"], rows=rows)
    ref = {k: data[k] for k in ("e_final", "e_rms")}
    return check(name, prob, data["noise"], ref, ck["tol"])


PILOT_STEPS = 100  # steps of the pilot run that estimates a baseline's run time (at the table's B)


def budgeted(name: str, config: dict, dt: float, seed: int, budget: float | None) -> dict:
    """``config`` with its duration shortened so that one timed run of ``name`` should take at
    most ``budget`` s. The estimate is B x steps / the rate of a pilot run (same B, at most
    ``PILOT_STEPS`` steps, compiled, fastest of two); fixed-step time is linear in the number of
    steps, so the rate measured at the shorter horizon stands for the table's. Adds
    ``pilot_rate``, ``pilot_steps``, ``estimated_s`` (for ``estimated_duration``), ``budget_s``
    and, when shortened, ``table_duration`` (the horizon of the table row, as the step caps do)
    and ``budget_capped``."""
    if budget is None or not budget > 0 or budget == float("inf"):
        return config
    full = BenchProblem(batch=config["batch"], duration=config["duration"], dt=dt, seed=seed)
    steps = min(full.n_steps, PILOT_STEPS)
    pilot = time_config(name, BenchProblem(batch=full.batch, duration=steps * dt, dt=dt, seed=seed), 0.0, 2)
    est = full.trajectory_steps / pilot["rate"]
    out = dict(
        config,
        pilot_rate=pilot["rate"],
        pilot_steps=steps,
        estimated_s=est,
        budget_s=float(budget),
        estimated_duration=config["duration"],
    )  # the horizon estimated (after any step cap)
    if est > budget:
        short = max(steps, int(budget * pilot["rate"] // full.batch))  # never below the pilot
        if short < full.n_steps:
            out.update(
                duration=short * dt, table_duration=config.get("table_duration", config["duration"]), budget_capped=True
            )
    return out


def run_spec(spec: dict) -> dict:
    """Execute a worker spec: optional correctness check, then the timed configurations.

    spec: {"impl", "configs": [{"batch", "duration"}], "dt", "seed", "min_time", "max_reps",
    "check": None | {"batch", "duration", "tol", "path" (npz with noise and the usvjax
    statistics)}, "budget": None | seconds (``budgeted``)}. A failed check skips the timings
    (a fast wrong answer is not a result).
    """
    name = spec["impl"]
    out = {"impl": name, "skipped": availability(name), "check": None, "results": []}
    if out["skipped"]:
        return out
    ck = spec.get("check")
    if ck and name not in ENGINES:  # the baselines only (usvjax-env has a sea: nothing to agree with)
        out["check"] = _check_from_file(name, ck, spec, ck["path"], "default")
        if per_row(name) and ck.get("path_varied"):
            # the same check on rows with distinct gains, nominal model and plant factors
            varied = _check_from_file(name, ck, spec, ck["path_varied"], "varied")
            out["check"]["varied_rows"] = varied
            out["check"]["passed"] = out["check"]["passed"] and varied["passed"]
            for k, v in varied.items():
                if k.startswith("max_abs_diff_"):
                    out["check"][k] = max(out["check"][k], v)
        if not out["check"]["passed"]:
            return out
    for c in spec["configs"]:
        c = budgeted(name, c, spec["dt"], spec["seed"], spec.get("budget"))
        prob = BenchProblem(batch=c["batch"], duration=c["duration"], dt=spec["dt"], seed=spec["seed"])
        r = time_config(name, prob, spec.get("min_time", 1.0), spec.get("max_reps", 3))
        if name == "usvjax" and c.get("part") == "table":
            # the same run with the full in-scan statistics of a study
            full = time_config("usvjax_full", prob, spec.get("min_time", 1.0), spec.get("max_reps", 3))
            r.update(
                rate_full=full["rate"], compile_full_s=full["compile_s"], run_peak_rss_full_mb=full["run_peak_rss_mb"]
            )
        r.update({k: v for k, v in c.items() if k not in r})
        out["results"].append(r)
    return out
