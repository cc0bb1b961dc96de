"""The three searches, with one budget accounting: every simulated candidate counts as one
simulation (a gradient evaluation = forward + backward of one start counts as one; its wall
time is recorded, so both budgets can be compared), every batch's wall time is measured; the
first compilation of each method's program runs (and is logged) before its clock starts.

``gradient``: multi-start Adam (optax) on theta, all starts in one batch, projected to
abs(theta) <= THETA_MAX. ``cmaes``: pycma's ask/tell, the population in one batch. ``random``:
uniform draws of the bounded space, in batches. Each returns a ``Trace``; ``on_batch(trace)``, if
given, is called after every batch.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np

from ._objectives import score
from ._problem import Problem
from ._space import THETA_MAX


class MissingExtra(RuntimeError):
    """optax or cma is not installed (the optional ``falsify`` extra)."""


def require(name: str):
    """Import ``name`` (``optax``, ``cma``) or raise ``MissingExtra`` with one line."""
    try:
        return __import__(name)
    except ImportError:
        raise MissingExtra(f"usvjax falsify needs {name}, an optional extra: pip install -e '.[falsify]'") from None


@dataclasses.dataclass
class Trace:
    """Every evaluated candidate of one search: per batch ``iteration``, the candidate's index
    ``start`` in it, the cumulative ``simulations`` and ``wall_s`` after its batch, its exact
    ``results`` (every objective column) and ``physical`` values."""

    method: str
    objective: str
    iteration: list = dataclasses.field(default_factory=list)
    start: list = dataclasses.field(default_factory=list)
    simulations: list = dataclasses.field(default_factory=list)
    wall_s: list = dataclasses.field(default_factory=list)
    results: list = dataclasses.field(default_factory=list)
    physical: list = dataclasses.field(default_factory=list)
    sims: int = 0
    clock: float = 0.0
    compile_s: float = 0.0

    def add(self, it: int, physical, results: dict, wall: float) -> None:
        n = len(physical)
        self.sims += n
        self.clock += wall
        self.iteration += [it] * n
        self.start += list(range(n))
        self.simulations += [self.sims] * n
        self.wall_s += [self.clock] * n
        self.results.append({k: np.asarray(v) for k, v in results.items()})
        self.physical.append(np.asarray(physical, dtype=np.float64))

    def columns(self) -> dict:
        res = {k: np.concatenate([r[k] for r in self.results]) for k in self.results[0]}
        return res

    def scores(self) -> np.ndarray:
        return score(self.columns(), self.objective, xp=np)

    def best(self) -> tuple[int, float]:
        """Index (into the evaluated candidates) and score of the worst case found."""
        s = self.scores()
        i = int(np.argmax(s))
        return i, float(s[i])

    def all_physical(self) -> np.ndarray:
        return np.concatenate(self.physical)


OnBatch = Callable[[Trace], None] | None
"""Called with the search's ``Trace`` after every batch (progress, keeping what an interrupted
search evaluated); it sees the trace, it changes nothing the search computes."""


def _report(on_batch: OnBatch, trace: Trace) -> None:
    if on_batch is not None:
        on_batch(trace)


def _timed(fn, *args):
    t0 = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - t0


def gradient(problem: Problem, objective: str, log: Callable[[str], None] = print, on_batch: OnBatch = None) -> Trace:
    optax = require("optax")
    spec, space = problem.spec, problem.space
    n = min(spec["starts"], spec["budget"])
    rng = np.random.default_rng(spec["seed"])
    theta = space.theta_of_physical(space.uniform(rng, n))  # uniform starts in the bounded space
    opt = optax.adam(spec["learning_rate"])
    state = opt.init(theta)
    fn = problem.gradient(objective, n)
    trace = Trace("gradient", objective)
    _, compile_s = _timed(fn, theta)  # compile (and one evaluation) outside the budget's clock
    trace.compile_s = compile_s
    log(f"  gradient: {n} starts, compiled in {compile_s:.1f} s")
    it = 0
    while trace.sims + n <= spec["budget"]:
        (s, res, g), wall = _timed(fn, theta)
        trace.add(it, space.physical(theta), res, wall)
        _report(on_batch, trace)
        updates, state = opt.update(-g, state, theta)  # ascent on the score
        theta = np.clip(theta + np.asarray(updates), -THETA_MAX, THETA_MAX)
        it += 1
    return trace


def cmaes(problem: Problem, objective: str, log: Callable[[str], None] = print, on_batch: OnBatch = None) -> Trace:
    cma = require("cma")
    spec, space = problem.spec, problem.space
    pop = spec["population"]
    es = cma.CMAEvolutionStrategy(
        np.zeros(space.dim),
        spec["sigma"],
        {"popsize": pop, "seed": spec["seed"] + 1, "verbose": -9, "bounds": [-THETA_MAX, THETA_MAX]},
    )
    trace = Trace("cmaes", objective)
    _, compile_s = _timed(problem.evaluate, space.uniform(np.random.default_rng(0), pop))
    trace.compile_s = compile_s
    log(f"  cmaes: population {pop}, compiled in {compile_s:.1f} s")
    it = 0
    while trace.sims + pop <= spec["budget"]:
        X = np.asarray(es.ask(), dtype=np.float64)
        x = space.physical(X)
        res, wall = _timed(problem.evaluate, x)
        trace.add(it, x, res, wall)
        _report(on_batch, trace)
        es.tell(list(X), list(-score(res, objective, xp=np)))
        it += 1
    return trace


def random(problem: Problem, objective: str, log: Callable[[str], None] = print, on_batch: OnBatch = None) -> Trace:
    spec, space = problem.spec, problem.space
    rng = np.random.default_rng(spec["seed"] + 2)
    trace = Trace("random", objective)
    _, compile_s = _timed(problem.evaluate, space.uniform(np.random.default_rng(0), spec["batch"]))
    trace.compile_s = compile_s
    log(f"  random: batches of {spec['batch']}, compiled in {compile_s:.1f} s")
    it = 0
    while trace.sims < spec["budget"]:
        m = min(spec["batch"], spec["budget"] - trace.sims)
        x = space.uniform(rng, spec["batch"])[:m]  # evaluate pads the last batch to the compiled shape
        res, wall = _timed(problem.evaluate, x)
        trace.add(it, x, res, wall)
        _report(on_batch, trace)
        it += 1
    return trace


SEARCHES: dict[str, Callable] = {"gradient": gradient, "cmaes": cmaes, "random": random}
