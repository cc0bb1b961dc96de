"""Ocean current: speed and direction in the earth frame, constant or slowly varying.

``current.kind``: ``none``; ``constant`` (speed V_c [m/s] towards ``direction`` beta_c [deg] in the
earth frame, x north / y east as the paper's; 0 deg = towards +x); ``gauss_markov``: speed and
direction each a first-order Gauss-Markov process (Fossen 2011, sec. 8.3, "V_c_dot + mu V_c = w"
with a saturating limit), here in its exact discrete form held over each step:
V_{k+1} = V_mean + phi (V_k - V_mean) + sigma sqrt(1 - phi^2) n_k, phi = exp(-dt / T), clipped
to [``speed_min``, ``speed_max``]; the direction likewise (no limit); both start in their
stationary law. The current enters the vessel through the relative velocity nu_r = nu - nu_c
(``_maneuvering``), never as a force. Its own acceleration (a change between steps) exerts no
force: the model is the constant irrotational current of Fossen's relative-velocity form, redrawn
once per step.
"""

from __future__ import annotations

import dataclasses
from typing import Annotated, Any, NamedTuple, cast

import jax.numpy as jnp

from ..fields import finite, non_negative_finite, positive_finite, positive_or_inf, spec
from ._environment import SEA_COMPONENTS, SeaComponent, register_sea_component


def _s(check, unit, doc):
    return spec(check, unit, doc, hidden_default=True)


class CurrentParams(NamedTuple):
    """Traced current numbers (``[current]``)."""

    speed: Annotated[float, _s(non_negative_finite, "m/s", "mean current speed V_c")] = 0.0
    direction: Annotated[float, _s(finite, "deg", "direction the current flows towards, earth frame (0: +x)")] = 0.0
    speed_std: Annotated[float, _s(non_negative_finite, "m/s", "gauss_markov: stationary std of the speed")] = 0.05
    speed_time: Annotated[float, _s(positive_finite, "s", "gauss_markov: time constant of the speed")] = 300.0
    speed_min: Annotated[float, _s(non_negative_finite, "m/s", "gauss_markov: lower limit of the speed")] = 0.0
    speed_max: Annotated[float, _s(positive_or_inf, "m/s", "gauss_markov: upper limit of the speed")] = float("inf")
    direction_std: Annotated[float, _s(non_negative_finite, "deg", "gauss_markov: stationary std of direction")] = 5.0
    direction_time: Annotated[float, _s(positive_finite, "s", "gauss_markov: time constant of the direction")] = 600.0


class CurrentState(NamedTuple):
    """A current's memory: (speed [m/s], direction [deg]) (2,) and the numbers of its kind that
    stay fixed over a run, computed once at t = 0 (``_Current.coefficients``)."""

    x: jnp.ndarray
    c: Any


def init(kind: str, p: CurrentParams, n0, n1, dtype):
    """Memory (speed, direction [deg]) at t = 0 from two standard normals."""
    return SEA_COMPONENTS["current"].kind(kind)().init(p, (n0, n1), None, 0.0, dtype).x


def step(kind: str, p: CurrentParams, state, n0, n1, dt):
    """``(velocity (2,) earth frame [m/s] held over the step, new memory)``."""
    comp = cast("_Current", SEA_COMPONENTS["current"].kind(kind)())
    vc, new = comp.step(p, CurrentState(state, comp.coefficients(p, dt)), (n0, n1), dt)
    return vc, new.x


def _velocity(speed, direction):
    """Earth-frame velocity (2,) [m/s] of ``speed`` [m/s] towards ``direction`` [deg]."""
    beta = jnp.deg2rad(direction)
    return jnp.stack([speed * jnp.cos(beta), speed * jnp.sin(beta)])


class _Current(SeaComponent):
    """An ocean current kind: memory a ``CurrentState`` (speed [m/s], direction [deg]) (2,) and
    the kind's fixed numbers; held value its earth-frame velocity (2,) [m/s] (or None), no force
    (it enters through nu_r)."""

    section = "current"

    def coefficients(self, params, dt) -> Any:
        """The numbers that do not change over a run at step ``dt`` [s] (none)."""
        return ()

    def memory(self, params, n, dtype):
        """(speed, direction) at t = 0 from the section's two standard normals ``n``."""
        return jnp.zeros((2,), dtype)

    def init(self, params, n, key, dt, dtype):
        return CurrentState(self.memory(params, n, dtype), self.coefficients(params, dt))


@register_sea_component
class NoCurrent(_Current):
    """No current."""

    name = "none"
    active = False


@register_sea_component
class ConstantCurrent(_Current):
    """A constant current: V_c = ``speed`` [m/s] towards beta_c = ``direction`` [deg], earth frame.

    nu_c (earth) = V_c (cos beta_c, sin beta_c), x north / y east as the paper's."""

    name = "constant"

    def coefficients(self, params, dt):
        return _velocity(params.speed, params.direction)  # computed once: nothing of it changes

    def step(self, params, state, n, dt):
        return state.c, state


@register_sea_component
class GaussMarkovCurrent(_Current):
    """Speed and direction each a first-order Gauss-Markov process (Fossen 2011, sec. 8.3), exact
    discrete form held over each step.

    V_{k+1} = V_mean + phi (V_k - V_mean) + sigma sqrt(1 - phi^2) n_k, phi = exp(-dt / T), clipped
    to [``speed_min``, ``speed_max``]; the direction likewise (no limit); both start in their
    stationary law (the speed clipped)."""

    name = "gauss_markov"
    uses_noise = True

    def coefficients(self, params, dt):
        """(phi_V, sigma_V sqrt(1 - phi_V^2), phi_beta, sigma_beta sqrt(1 - phi_beta^2))."""
        p = params
        a = jnp.exp(-dt / p.speed_time)
        b = jnp.exp(-dt / p.direction_time)
        return a, p.speed_std * jnp.sqrt(1.0 - a * a), b, p.direction_std * jnp.sqrt(1.0 - b * b)

    def memory(self, params, n, dtype):
        p, (n0, n1) = params, n
        v = jnp.clip(p.speed + p.speed_std * n0, p.speed_min, p.speed_max)
        return jnp.stack([v, p.direction + p.direction_std * n1]).astype(dtype)

    def step(self, params, state, n, dt):
        p, (n0, n1), (a, ga, b, gb) = params, n, state.c
        speed, direction = state.x[0], state.x[1]
        v = p.speed + a * (speed - p.speed) + ga * n0
        d = p.direction + b * (direction - p.direction) + gb * n1
        new = jnp.stack([jnp.clip(v, p.speed_min, p.speed_max), d]).astype(state.x.dtype)
        return _velocity(speed, direction), state._replace(x=new)


KINDS: tuple[str, ...] = SEA_COMPONENTS["current"].kinds()
"""The registered current kinds: the config's choices of ``current.kind``."""


@dataclasses.dataclass(frozen=True)
class CurrentSpec:
    """Structural: the current model."""

    kind: Annotated[str, spec(doc="ocean current model", choices=KINDS, hidden_default=True)] = "none"
