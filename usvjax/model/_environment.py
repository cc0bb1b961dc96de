"""The sea around the vessel: ocean current, wind and waves (structural kinds, traced numbers).

The engine asks the environment, once per step, for the values held over the step (``step``:
slowly varying current, gusts, the wave filter's state, drawn from the trajectory's key so
results do not depend on batch or chunk layout) and, at every RK4 stage, for the forces and the
current those values produce at the vessel's state (``forces``). The default environment has
none of them and costs nothing: the engine does not call it (``active`` is False).

The sea's components are forcing kinds (``_forcing``): each kind of ``current.kind``,
``wind.kind`` and ``waves.kind`` is a ``SeaComponent`` subclass registered in its section's
registry in ``SEA_COMPONENTS``, from which that key's config choices come; ``Sea`` (``_sea``)
composes one kind per section.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar, NamedTuple, TypeVar

import jax.numpy as jnp
import numpy as np

from ._forcing import Forcing, Registry


class NoEnvironment(NamedTuple):
    """Traced numbers of an environment without current, wind or waves (none)."""


@dataclasses.dataclass(frozen=True)
class Environment:
    """Structural choices of the sea. This base has none of current, wind or waves."""

    Params = NoEnvironment

    @property
    def active(self) -> bool:
        return False

    def init(self, params, key, dtype) -> Any:
        """The environment's memory at t = 0 (a pytree per trajectory)."""
        return ()

    def step(self, params, state, key, k, t, dt) -> tuple[Any, Any]:
        """``(held, new_state)``: the values held over step k (from t [s]) and the memory after it."""
        return (), state

    def forces(self, params, held, plant, cos_psi, sin_psi) -> tuple[Any, Any]:
        """``(tau_env, current)`` at a state: body-frame forces (3,) [N, N, N m] or None, and the
        current's earth-frame velocity (2,) [m/s] or None."""
        return None, None


class SeaComponent(Forcing):
    """A kind of one section of the sea (``current``, ``wind`` or ``waves``): stateless, its
    numbers that section's ``Params`` (``CurrentParams``, ``WindParams``, ``WaveParams``).

    The sea draws its random numbers for all sections at once (``_sea_noise``: four standard
    normals per step and four at t = 0, two per section in the order current, waves), so that
    each section's numbers keep their place whatever the other sections' kinds are; a component
    reads its section's pair. Defaults: no memory (``()``), nothing held (None), no force (None)."""

    section: ClassVar[str]
    """The config section: ``current``, ``wind`` or ``waves``."""
    active: ClassVar[bool] = True
    """False for the section's ``none`` (the sea is off when every section is)."""

    def init(self, params, n, key, dt: float, dtype) -> Any:
        """The memory at t = 0 from the section's two standard normals ``n`` (2,) (and the
        trajectory's ``key`` for numbers of its own; ``dt`` the run's step [s])."""
        return ()

    def step(self, params, state, n, dt) -> tuple[Any, Any]:
        """``(held, new_state)``: the values held over the step from that step's two standard
        normals ``n`` (2,) (zeros when no section ``uses_noise``), and the memory after it."""
        return None, state

    def forces(self, params, held, plant, cos_psi, sin_psi) -> Any:
        """Body-frame force and moment (three components) [N, N, N m] at a state, or None."""
        return None


C = TypeVar("C", bound=type[SeaComponent])

SEA_COMPONENTS: dict[str, Registry[type[SeaComponent]]] = {
    s: Registry(f"{s}", SeaComponent) for s in ("current", "wind", "waves")
}
"""The registered kinds of each section of the sea, in the order of the config's choices."""


def register_sea_component(cls: C) -> C:
    """Add a ``SeaComponent`` subclass to its ``section``'s registry (a class decorator)."""
    section = getattr(cls, "section", None)
    if section not in SEA_COMPONENTS:
        raise TypeError(f"sea component {cls.__name__} needs section one of {list(SEA_COMPONENTS)}, got {section!r}")
    SEA_COMPONENTS[section].register(cls)
    return cls


def table_row(table, index, dtype):
    """Row ``index`` (traced, a whole number; clipped to the table) of a constant ``table``, as
    ``jnp.take(table, clip(index), axis=0)`` gives it, bit for bit, but by a chain of selects: no
    ``gather`` in the program (which the fused engine does not translate)."""
    t = np.asarray(table)
    i = jnp.clip(jnp.asarray(index, jnp.int32), 0, len(t) - 1)
    row = jnp.asarray(t[0], dtype)
    for j in range(1, len(t)):
        row = jnp.where(i == j, jnp.asarray(t[j], dtype), row)
    return row
