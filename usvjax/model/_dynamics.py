"""The plant: kinematics and kinetics of the underactuated surface vessel, eq. (1)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import jax.numpy as jnp

from ._params import VesselParams


class PlantState(NamedTuple):
    """Vessel state: position x, y [m] (earth frame), yaw psi [rad], surge u, sway v [m/s],
    yaw rate r [rad/s]. Each leaf is a scalar (or ``(B,)`` inside a batch)."""

    x: jnp.ndarray
    y: jnp.ndarray
    psi: jnp.ndarray
    u: jnp.ndarray
    v: jnp.ndarray
    r: jnp.ndarray


def plant_rhs(
    state: PlantState,
    tau_u: jnp.ndarray,
    tau_r: jnp.ndarray,
    tau_w: jnp.ndarray | Sequence[jnp.ndarray],
    params: VesselParams,
    cos_psi: jnp.ndarray | None = None,
    sin_psi: jnp.ndarray | None = None,
) -> PlantState:
    """Time derivative of the plant state, eq. (1).

    Args:
        state: the vessel state.
        tau_u: surge force [N]. tau_r: yaw moment [N m].
        tau_w: disturbances ``(tau_w1, tau_w2, tau_w3)`` [N, N, N m], a length-3 sequence.
        params: the *plant's* inertia and damping (may differ from the controller's model).
        cos_psi, sin_psi: optional precomputed cos/sin of ``state.psi`` (reused, not recomputed).
    """
    p = params
    c = jnp.cos(state.psi) if cos_psi is None else cos_psi
    s = jnp.sin(state.psi) if sin_psi is None else sin_psi
    u, v, r = state.u, state.v, state.r
    # multiplications by reciprocals of the (per-trajectory constant) inertias: XLA hoists the
    # reciprocals out of the time loop, a division per stage would not be
    return PlantState(
        x=u * c - v * s,
        y=u * s + v * c,
        psi=r,
        u=(p.m22 * v * r - p.d11 * u + tau_u + tau_w[0]) * (1.0 / p.m11),
        v=(-p.m11 * u * r - p.d22 * v + tau_w[1]) * (1.0 / p.m22),
        r=((p.m11 - p.m22) * u * v - p.d33 * r + tau_r + tau_w[2]) * (1.0 / p.m33),
    )
