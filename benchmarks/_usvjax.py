"""The code under test: usvjax's one batch entry (``usvjax.batch``: padded and sharded over
the host devices that the CLI creates, one per core), default structure and params.

Two observers are timed: ``TrackingError`` (e_final and e_rms, the same statistics the
baselines compute: the ratio columns use it) and the full in-scan ``Statistics`` of a study
(all ``usvjax.metrics.COLUMNS`` plus V6* every step: reported beside it).

``usvjax-env`` is the same engine and the same path with the sea on (``ENV_KINDS``,
``ENV_NUMBERS``: a constant 0.3 m/s current, an 8 m/s wind with Davenport gusts and a JONSWAP sea
of WMO code 2, ``usvjax.model``'s defaults otherwise), to show what the environment costs when it
is on; the default row has none of it (no op of its program comes from the environment's
modules, ``tests/test_bench_env.py``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ._problem import BenchProblem, row_parameters

NAME = "usvjax"


def available() -> str | None:
    return None


# the sea of the ``usvjax-env`` row: kinds (structural) and numbers (traced)
ENV_KINDS = {"current": "constant", "wind": "gusts", "waves": "jonswap"}
ENV_NUMBERS = {
    "current": {"speed": 0.3, "direction": 90.0},
    "wind": {"speed": 8.0, "direction": 45.0},
    "waves": {"sea_state": 2.0, "direction": 30.0},
}


def structure(problem: BenchProblem, dtype: str = "float64", env: bool = False):
    from usvjax.model import Sea
    from usvjax.simulate import Structure

    s = Structure(dt=problem.dt, duration=problem.duration, dtype=dtype)
    return dataclasses.replace(s, environment=Sea(**ENV_KINDS, dt=problem.dt)) if env else s


def sea_params(batch: int):
    """``SeaParams`` of ``ENV_NUMBERS`` for ``batch`` rows (the model's defaults elsewhere)."""
    from usvjax.model import CurrentParams, SeaParams, WaveParams, WindParams

    groups = {"current": CurrentParams, "wind": WindParams, "waves": WaveParams}
    return SeaParams(
        **{
            name: cls(**{f: np.full(batch, float(ENV_NUMBERS[name].get(f, d))) for f, d in cls()._asdict().items()})
            for name, cls in groups.items()
        }
    )


def params(problem: BenchProblem, env: bool = False):
    """Params for B trajectories, trajectory i keyed ``trajectory_key(seed, i)``: usvjax's
    defaults, with the per-row numbers of ``row_parameters`` (nominal model, plant factors,
    gains, amplitude) in their places."""
    import jax

    from usvjax.batch import trajectory_keys
    from usvjax.controller import PaperGains
    from usvjax.metrics import MetricParams
    from usvjax.model import MassDampingScale, VesselParams
    from usvjax.simulate import Params

    B = problem.batch
    rows = row_parameters(problem)
    p = jax.tree.map(lambda x: np.full(B, x, dtype=np.float64), Params(observer=MetricParams()))
    gains = p.gains._replace(**{n: rows[n] for n in PaperGains._fields if n in rows})
    return p._replace(
        # per-row (B,) arrays in the scalar-annotated fields: a batch of parameters
        nominal=VesselParams(**{n: rows[n] for n in VesselParams._fields}),  # type: ignore[arg-type]
        scale=MassDampingScale(**{n: rows[f"scale_{n}"] for n in MassDampingScale._fields}),  # type: ignore[arg-type]
        gains=gains,
        disturbance=p.disturbance._replace(amplitude=rows["amplitude"]),
        key=trajectory_keys(problem.seed, np.arange(B)),
        env=sea_params(B) if env else (),
    )


def compile(problem: BenchProblem, dtype: str = "float64", full: bool = False, env: bool = False):  # noqa: A001
    """Trace and compile the batch for this problem (``env``: with ``ENV_KINDS``, ``ENV_NUMBERS``); returns
    (compiled, prepared params, B)."""
    from usvjax.batch import compile as compile_batch
    from usvjax.metrics import Statistics, TrackingError
    from usvjax.simulate import shared_leaves

    observer = Statistics() if full else TrackingError()
    p = params(problem, env)
    # what a study passes (``Study.shared``): the leaves equal in every row, unbatched where bit for bit
    return compile_batch(structure(problem, dtype, env), p, observer, shared=shared_leaves(p))  # type: ignore[arg-type]  # both Observers


def prepare(problem: BenchProblem) -> None:
    """Nothing global (compiles per shape)."""


def simulate(problem: BenchProblem, noise=None, seed: int = 0, dtype: str = "float64") -> dict:
    """Run through ``usvjax.batch.run`` (noise is usvjax's own); returns all statistics."""
    from usvjax.batch import run
    from usvjax.metrics import Statistics

    if noise is not None:
        raise ValueError("usvjax draws its own disturbance")
    stats, _ = run(structure(problem, dtype), params(problem), Statistics())
    return stats


def usvjax_reference(problem: BenchProblem) -> tuple[np.ndarray, dict]:
    """usvjax's run of ``problem`` and the disturbance it applied: ``(noise, stats)``.

    ``noise`` ``(B, N + 1, 3)`` [N, N, N m] is what usvjax's plant received in each step (its
    recorded ``tau_w1..3`` channels, every step), so the baselines can be fed exactly usvjax's
    draws whatever generator the engine uses; ``stats`` are usvjax's statistics of the same run
    (recording does not change them). Meant for small problems (B x (N + 1) x 3 doubles).
    """
    from usvjax.batch import run
    from usvjax.metrics import Statistics
    from usvjax.simulate import RecordSpec

    rec = RecordSpec(channels=("tau_w1", "tau_w2", "tau_w3"), every=1)
    stats, recs = run(structure(problem), params(problem), Statistics(), rec)
    assert recs is not None  # run() records when given the RecordSpec rec
    noise = np.stack([recs["tau_w1"], recs["tau_w2"], recs["tau_w3"]], axis=-1).astype(np.float64)
    return noise, stats


def recording_consistency(problem: BenchProblem, stats: dict) -> float:
    """max |e_final(recorded run) - e_final(unrecorded run)|: recording must not change a run
    (the benchmark times the unrecorded path and checks the baselines on the recorded one)."""
    return float(np.max(np.abs(np.asarray(simulate(problem)["e_final"]) - np.asarray(stats["e_final"]))))


def usvjax_disturbance(problem: BenchProblem) -> np.ndarray:
    """The disturbance samples usvjax applies, ``(B, N + 1, 3)`` (see ``usvjax_reference``)."""
    return usvjax_reference(problem)[0]
