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

from . import _current, _waves, _wind  # noqa: F401  (register the sea's kinds)
from ._current import CurrentParams
from ._environment import SEA_COMPONENTS, Environment, SeaComponent
from ._sea_noise import TAG_INIT, normals, step_normals
from ._waves import WaveParams
from ._wind import WindParams


class SeaParams(NamedTuple):
    """Traced numbers of the sea: ``[current]``, ``[wind]``, ``[waves]``."""

    current: CurrentParams = CurrentParams()
    wind: WindParams = WindParams()
    waves: WaveParams = WaveParams()


class SeaState(NamedTuple):
    """The sea's memory, one per section: the current's (speed, direction), the wave filter's
    (x, x') and the wind's gust harmonics, each with the section's numbers that stay fixed over
    the run (computed once at t = 0)."""

    current: Any
    waves: Any
    wind: Any


class SeaHeld(NamedTuple):
    """Values held over one step: current velocity (2,) [m/s] earth frame (or None), the wind
    speed [m/s] (mean + gust, ``WindHeld``), the wave filter outputs (y, y_q) (2,) [m]
    (``WaveHeld``), each section's with its fixed numbers."""

    current: Any
    wind: Any
    waves: Any


NOISE_SLOTS: dict[str, tuple[int, ...]] = {"current": (0, 1), "wind": (), "waves": (2, 3)}
"""Which of the four standard normals drawn per step (and at t = 0) each section reads: fixed, so a
section's numbers are the same whatever the other sections' kinds. A kind that needs more normals
draws them under a stream tag of its own (``_sea_noise``): drawing more than four here would
reorder these four (``normals`` puts all cosines before all sines) and change every result."""


@dataclasses.dataclass(frozen=True)
class Sea(Environment):
    """Structural choices of the sea: ``current.kind``, ``wind.kind``, ``waves.kind`` (names of
    registered ``SeaComponent`` kinds, ``SEA_COMPONENTS``) and the step dt [s] (the gust
    harmonics' rotation per step; ``build_structure`` sets it to ``simulation.dt``)."""

    current: str = "none"
    wind: str = "none"
    waves: str = "none"
    dt: float = 0.01

    Params = SeaParams  # type: ignore[assignment]  # each environment has its own Params class

    def __post_init__(self):
        self.components()  # ValueError (one line) for an unregistered kind

    def components(self) -> dict[str, SeaComponent]:
        """The kind of each section, in the order current, wind, waves (``SeaParams``' order)."""
        kinds = {"current": self.current, "wind": self.wind, "waves": self.waves}
        return {section: SEA_COMPONENTS[section].kind(name)() for section, name in kinds.items()}

    @property
    def active(self) -> bool:
        return any(c.active for c in self.components().values())

    def init(self, params: SeaParams, key, dtype) -> SeaState:
        n = normals(key, TAG_INIT, jnp.zeros((1,), jnp.int32), 4, dtype)[0]
        c = self.components()
        cur = c["current"].init(params.current, _slots(n, "current"), key, self.dt, dtype)
        wav = c["waves"].init(params.waves, _slots(n, "waves"), key, self.dt, dtype)
        wind = c["wind"].init(params.wind, _slots(n, "wind"), key, self.dt, dtype)
        return SeaState(cur, wav, wind)

    def step(self, params: SeaParams, state: SeaState, key, k, t, dt) -> tuple[SeaHeld, SeaState]:
        c = self.components()
        noisy = any(comp.uses_noise for comp in c.values())
        dtype = state.current.x.dtype
        n = step_normals(key, k, 4, dtype) if noisy else jnp.zeros((4,), dtype)
        vc, cur = c["current"].step(params.current, state.current, _slots(n, "current"), dt)
        wind, wnd = c["wind"].step(params.wind, state.wind, _slots(n, "wind"), dt)
        waves, wav = c["waves"].step(params.waves, state.waves, _slots(n, "waves"), dt)
        return SeaHeld(vc, wind, waves), SeaState(cur, wav, wnd)

    def forces(self, params: SeaParams, held: SeaHeld, plant, cos_psi, sin_psi):
        c = jnp.cos(plant.psi) if cos_psi is None else cos_psi
        s = jnp.sin(plant.psi) if sin_psi is None else sin_psi
        parts = []
        # current (no force: it enters through nu_r), wind, waves: SeaParams' and SeaHeld's order
        for comp, p_sec, h_sec in zip(self.components().values(), params, held, strict=True):
            f = comp.forces(p_sec, h_sec, plant, c, s)
            if f is not None:
                parts.append(f)
        tau = None
        if parts:
            tau = jnp.stack([sum(p[i] for p in parts) for i in range(3)])
        return tau, held.current


def _slots(n, section: str) -> tuple:
    """The section's standard normals among the four ``n``."""
    return tuple(n[i] for i in NOISE_SLOTS[section])
