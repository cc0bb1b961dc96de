"""The sea as an environment of the engine: ocean current, wind and waves composed.

``Sea`` implements the environment protocol (``_environment``): ``init`` draws each model's
memory at t = 0, ``step`` (once per step) the values held over the step -- the current's
earth-frame velocity, the gust speed, the wave filter's outputs -- and ``forces`` (every RK4
stage) the body-frame wind and wave forces and the current at the vessel's state. The engine adds
the forces to the ``[disturbance]`` (the existing kinds compose with the sea) and hands the
current to the vessel, which uses it in the relative velocity. Every random number comes from the
trajectory's key through counter-based Threefry (``_sea_noise``): per step from the step index,
at t = 0 from fixed counters, so results do not depend on batch, chunk or device layout.
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

import jax.numpy as jnp

from . import _current as current_model
from . import _waves as wave_model
from . import _wind as wind_model
from ._current import CurrentParams
from ._environment import Environment
from ._sea_noise import TAG_INIT, normals, step_normals, uniforms
from ._waves import WaveParams
from ._wind import WindParams


class SeaParams(NamedTuple):
    """Traced numbers of the sea: ``[current]``, ``[wind]``, ``[waves]``."""

    current: CurrentParams = CurrentParams()
    wind: WindParams = WindParams()
    waves: WaveParams = WaveParams()


class SeaState(NamedTuple):
    """The sea's memory: current (speed, direction), wave filter (x, x'), gust harmonics."""

    current: jnp.ndarray
    waves: jnp.ndarray
    gusts: Any


class SeaHeld(NamedTuple):
    """Values held over one step: current velocity (2,) [m/s] earth frame (or None), wind speed
    [m/s] (mean + gust), wave filter outputs (y, y_q) (2,) [m]."""

    current: Any
    wind: Any
    waves: Any


@dataclasses.dataclass(frozen=True)
class Sea(Environment):
    """Structural choices of the sea: ``current.kind``, ``wind.kind``, ``waves.kind`` and the step
    dt [s] (the gust harmonics' rotation per step; ``build_structure`` sets it to
    ``simulation.dt``)."""

    current: str = "none"
    wind: str = "none"
    waves: str = "none"
    dt: float = 0.01

    Params = SeaParams  # type: ignore[assignment]  # each environment has its own Params class

    @property
    def active(self) -> bool:
        return (self.current, self.wind, self.waves) != ("none", "none", "none")

    def init(self, params: SeaParams, key, dtype) -> SeaState:
        n = normals(key, TAG_INIT, jnp.zeros((1,), jnp.int32), 4, dtype)[0]
        cur = current_model.init(self.current, params.current, n[0], n[1], dtype)
        wav = wave_model.init(self.waves, params.waves, n[2], n[3], self.dt, dtype)
        gusts: Any = ()  # no gust memory unless the wind has gusts
        if self.wind == "gusts":
            u = uniforms(key, TAG_INIT, jnp.arange(1, 3, dtype=jnp.int32), wind_model.N_GUST, dtype)
            gusts = wind_model.gust_init(params.wind, u[0], u[1], self.dt, dtype)
        return SeaState(cur, wav, gusts)

    def step(self, params: SeaParams, state: SeaState, key, k, t, dt) -> tuple[SeaHeld, SeaState]:
        noisy = self.current == "gauss_markov" or self.waves != "none"
        n = step_normals(key, k, 4, state.waves.dtype) if noisy else jnp.zeros((4,), state.waves.dtype)
        vc, cur = current_model.step(self.current, params.current, state.current, n[0], n[1], dt)
        wind, gusts = None, state.gusts
        if self.wind != "none":
            wind = params.wind.speed
            if self.wind == "gusts":
                ug, gusts = wind_model.gust_step(state.gusts)
                wind = wind + ug
        waves, wav = None, state.waves
        if self.waves != "none":
            waves, wav = wave_model.step(self.waves, params.waves, state.waves, n[2], n[3], dt)
        return SeaHeld(vc, wind, waves), SeaState(cur, wav, gusts)

    def forces(self, params: SeaParams, held: SeaHeld, plant, cos_psi, sin_psi):
        c = jnp.cos(plant.psi) if cos_psi is None else cos_psi
        s = jnp.sin(plant.psi) if sin_psi is None else sin_psi
        parts = []
        if self.wind != "none":
            # the air moves independently of the water: relative wind from the velocity over ground
            parts.append(wind_model.forces(params.wind, held.wind, plant.u, plant.v, c, s))
        if self.waves != "none":
            parts.append(wave_model.forces(self.waves, params.waves, held.waves, c, s))
        tau = None
        if parts:
            tau = jnp.stack([sum(p[i] for p in parts) for i in range(3)])
        return tau, held.current
