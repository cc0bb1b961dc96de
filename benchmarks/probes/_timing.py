"""Timing helpers for the probes: best of several runs, wall and process CPU time."""

from __future__ import annotations

import time


def best_of(fn, reps: int = 5, min_time: float = 0.0):
    """Run ``fn()`` ``reps`` times (at least until ``min_time`` s); returns (best wall s, the
    process CPU s of that run, last result). ``fn`` must block until its result is ready."""
    best, cpu, out, spent, i = float("inf"), 0.0, None, 0.0, 0
    while i < reps or spent < min_time:
        w0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        w, c = time.perf_counter() - w0, time.process_time() - c0
        spent += w
        i += 1
        if w < best:
            best, cpu = w, c
    return best, cpu, out


def interleaved(runs: dict, rounds: int) -> dict:
    """Each of ``runs`` (name -> a function that blocks until its result is ready) called once per
    round, in turn, ``rounds`` times; returns the best wall s of each (interleaving spreads the
    machine's drift over every variant)."""
    best = {name: float("inf") for name in runs}
    for _ in range(rounds):
        for name, go in runs.items():
            t0 = time.perf_counter()
            go()
            best[name] = min(best[name], time.perf_counter() - t0)
    return best


def machine_load() -> str:
    import os

    return "load average " + "/".join(f"{x:.2f}" for x in os.getloadavg())
