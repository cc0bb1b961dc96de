"""Wind: a mean speed and direction, gusts from the Davenport spectrum, forces from Blendermann's
wind coefficients.

Forces (Fossen 2011 sec. 8.1; coefficients of W. Blendermann (1994), "Parameter identification of
wind loads on ships", J. Wind Eng. Ind. Aerodyn. 51, 339-351, as tabulated in MSS
``GNC/blendermann94.m``): with the relative wind u_rw = u - V_w cos(beta_w - psi),
v_rw = v - V_w sin(beta_w - psi), V_rw^2 = u_rw^2 + v_rw^2 and the angle of attack
gamma = -atan2(v_rw, u_rw) (0: wind on the bow),

    C_X = -C_Dl,AF cos(gamma) / den,  C_Y = C_Dt sin(gamma) / den,
    C_N = (s_L / L_oa - 0.18 (|gamma| - pi/2)) C_Y,
    den = 1 - delta/2 (1 - C_Dl / C_Dt) sin^2(2 gamma),  C_Dl = C_Dl,AF A_F / A_L,
    tau_wind = rho_a V_rw^2 / 2 (C_X A_F, C_Y A_L, C_N A_L L_oa),

C_Dl,AF the bow (|gamma| <= 90 deg) or stern value, rho_a = 1.224 kg/m^3 (MSS). Blendermann writes
C_N for gamma in [0, 180] deg; |gamma| extends it to port by symmetry (C_N odd in gamma). The
projected areas of the built-in vessels are not published: each vessel's ``defaults`` state the
assumed heights.

Gusts along the mean direction, V_w(t) = V_mean + u_g(t), with A. G. Davenport's (1961) spectrum
as given in SINTEF's SIMA/SIMO theory manual (4.4, "Environment", Davenport wind spectrum):

    S(omega) = 4 kappa V^2 r^2 / (omega (1 + r^2)^(4/3)),  r = omega L_r / (2 pi V),

whose variance is 6 kappa V^2 (integrate r (1+r^2)^(-4/3) dr: 3/2). The gust is a sum of
``N_GUST`` harmonics, one per logarithmic band of r in [``R_LOW``, ``R_HIGH``], at a frequency
drawn uniformly (in log r) within its band and a random phase, both from the trajectory's key,
with the band's exact variance (the harmonic amplitude a_i = sqrt(2 var_i)): the gust variance
is 6 kappa V^2 [(1 + R_LOW^2)^(-1/3) - (1 + R_HIGH^2)^(-1/3)] = 97.8 % of the spectrum's (the
rest is above r = 300, faster than a vessel responds). L_r = 1200 m is the constant of the
spectrum as public implementations write it (n S(n) = 4 kappa V^2 x^2 / (1 + x^2)^(4/3),
x = 1200 n / V); the default kappa = 0.0026 (turbulence intensity sqrt(6 kappa) = 12.5 %) was not
found in a consulted source and is an assumption to be set for a site. The harmonics advance by
an exact rotation per step.
"""

from __future__ import annotations

import dataclasses
from typing import Annotated, Any, NamedTuple

import jax.numpy as jnp
import numpy as np

from ..fields import finite, non_negative_finite, positive_finite, spec
from ._environment import SEA_COMPONENTS, SeaComponent, register_sea_component, table_row
from ._sea_noise import TAG_INIT, uniforms

N_GUST = 32
R_LOW, R_HIGH = 0.005, 300.0
AIR_DENSITY = 1.224  # [kg/m^3] (MSS blendermann94.m)

# Blendermann (1994) via MSS blendermann94.m: [C_Dt, C_Dl,AF(bow), C_Dl,AF(stern), delta, kappa]
BLENDERMANN = np.array(
    [
        [0.95, 0.55, 0.60, 0.80, 1.2],  # 1 car carrier
        [0.85, 0.65, 0.55, 0.40, 1.7],  # 2 cargo vessel, loaded
        [0.85, 0.55, 0.50, 0.40, 1.4],  # 3 cargo vessel, container on deck
        [0.90, 0.55, 0.55, 0.40, 1.4],  # 4 container ship, loaded
        [0.85, 0.60, 0.65, 0.65, 1.1],  # 5 destroyer
        [0.90, 0.60, 0.80, 0.55, 1.7],  # 6 diving support vessel
        [1.00, 0.85, 0.925, 0.10, 1.7],  # 7 drilling vessel (bow 0.70-1.00, stern 0.75-1.10: midpoints)
        [0.90, 0.45, 0.50, 0.80, 1.1],  # 8 ferry
        [0.95, 0.70, 0.70, 0.40, 1.1],  # 9 fishing vessel
        [0.70, 0.60, 0.65, 0.50, 1.1],  # 10 LNG tanker
        [0.90, 0.55, 0.80, 0.55, 1.2],  # 11 offshore supply vessel
        [0.90, 0.40, 0.40, 0.80, 1.2],  # 12 passenger liner
        [0.85, 0.55, 0.65, 0.60, 1.4],  # 13 research vessel
        [0.90, 0.55, 0.60, 0.60, 1.1],  # 14 speed boat
        [0.70, 0.90, 0.55, 0.40, 3.1],  # 15 tanker, loaded
        [0.70, 0.75, 0.55, 0.40, 2.2],  # 16 tanker, in ballast
        [0.85, 0.55, 0.55, 0.65, 1.1],  # 17 tender
    ]
)


def _vessel_type(v):
    return (
        None
        if float(v).is_integer() and 1 <= v <= len(BLENDERMANN)
        else (f"must be a whole number 1..{len(BLENDERMANN)} (Blendermann's vessel types)")
    )


_vessel_type.text = f"1 .. {len(BLENDERMANN)} (whole)"  # type: ignore[attr-defined]  # read by fields.check_text


def _s(check, unit, doc):
    return spec(check, unit, doc, hidden_default=True)


class WindParams(NamedTuple):
    """Traced wind numbers (``[wind]``). The areas' defaults are the paper vessel's, assumed (the
    paper gives no geometry): a 3 m x 1 m craft with 0.5 m above the waterline."""

    speed: Annotated[float, _s(non_negative_finite, "m/s", "mean wind speed (10 m)")] = 0.0
    direction: Annotated[float, _s(finite, "deg", "direction the wind blows towards, earth frame (0: +x)")] = 0.0
    gust_kappa: Annotated[float, _s(non_negative_finite, "", "Davenport surface drag coefficient kappa")] = 0.0026
    gust_length: Annotated[float, _s(positive_finite, "m", "Davenport reference length L_r")] = 1200.0
    frontal_area: Annotated[float, _s(positive_finite, "m²", "frontal projected area A_F")] = 0.5
    lateral_area: Annotated[float, _s(positive_finite, "m²", "lateral projected area A_L")] = 1.5
    length: Annotated[float, _s(positive_finite, "m", "length overall L_oa")] = 3.0
    lateral_centroid: Annotated[float, _s(finite, "m", "s_L: x of the centroid of A_L (Blendermann)")] = 0.0
    vessel_type: Annotated[float, _s(_vessel_type, "", "Blendermann vessel type (11 supply, 14 speed boat)")] = 14.0


class GustState(NamedTuple):
    """The gust harmonics: phasors (zc, zs) (N,) each = (cos, sin) of omega_i t + phi_i, their
    amplitudes a (N,) [m/s] and rotations per step (rc, rs) (N,) each = (cos, sin) of omega_i dt
    (separate arrays: XLA streams each contiguously instead of gathering every other element)."""

    zc: jnp.ndarray
    zs: jnp.ndarray
    a: jnp.ndarray
    rc: jnp.ndarray
    rs: jnp.ndarray


def band_fraction():
    """The fraction of Davenport's variance the harmonics carry."""
    return (1.0 + R_LOW**2) ** (-1.0 / 3.0) - (1.0 + R_HIGH**2) ** (-1.0 / 3.0)


def gust_init(p: WindParams, jitter, phase, dt, dtype) -> GustState:
    """The harmonics from N uniforms ``jitter`` (position in each band) and N uniforms ``phase``."""
    edges = jnp.geomspace(R_LOW, R_HIGH, N_GUST + 1).astype(dtype)
    lo, hi = edges[:-1], edges[1:]
    r = lo * jnp.exp(jitter * jnp.log(hi / lo))
    var = 6.0 * p.gust_kappa * p.speed**2 * ((1.0 + lo**2) ** (-1.0 / 3.0) - (1.0 + hi**2) ** (-1.0 / 3.0))
    omega = 2.0 * jnp.pi * p.speed * r / p.gust_length
    ph = 2.0 * jnp.pi * phase
    return GustState(
        jnp.cos(ph).astype(dtype),
        jnp.sin(ph).astype(dtype),
        jnp.sqrt(2.0 * var).astype(dtype),
        jnp.cos(omega * dt).astype(dtype),
        jnp.sin(omega * dt).astype(dtype),
    )


def gust_step(g: GustState):
    """``(gust speed u_g [m/s] at this step, the harmonics one step on)``: an exact rotation."""
    u = jnp.sum(g.a * g.zc)
    return u, g._replace(zc=g.zc * g.rc - g.zs * g.rs, zs=g.zc * g.rs + g.zs * g.rc)


def _row(p: WindParams, dtype):
    """Blendermann's row of the vessel type: (C_Dt, C_Dl,AF bow, C_Dl,AF stern, delta)."""
    return table_row(BLENDERMANN[:, :4], jnp.asarray(p.vessel_type, jnp.int32) - 1, dtype)


def coefficients(p: WindParams, gamma):
    """Blendermann's C_X, C_Y, C_N at angles of attack ``gamma`` [rad] (in [-pi, pi])."""
    row = _row(p, jnp.result_type(gamma))
    cdt, bow, stern, delta = row[0], row[1], row[2], row[3]
    cdl_af = jnp.where(jnp.abs(gamma) <= 0.5 * jnp.pi, bow, stern)
    cdl = cdl_af * p.frontal_area / p.lateral_area
    den = 1.0 - 0.5 * delta * (1.0 - cdl / cdt) * jnp.sin(2.0 * gamma) ** 2
    cx = -cdl_af * jnp.cos(gamma) / den
    cy = cdt * jnp.sin(gamma) / den
    cn = (p.lateral_centroid / p.length - 0.18 * (jnp.abs(gamma) - 0.5 * jnp.pi)) * cy
    return cx, cy, cn


class WindCoefficients(NamedTuple):
    """The wind's numbers that stay fixed over a run, computed once at t = 0
    (``wind_coefficients``) instead of at every RK4 stage: (cos, sin) of the wind direction,
    Blendermann's C_Dt, C_Dl,AF at the bow and the stern, the factors delta/2 (1 - C_Dl / C_Dt)
    of den for each, and s_L / L_oa."""

    cb: jnp.ndarray
    sb: jnp.ndarray
    cdt: jnp.ndarray
    bow: jnp.ndarray
    stern: jnp.ndarray
    k_bow: jnp.ndarray
    k_stern: jnp.ndarray
    cn0: jnp.ndarray


def wind_coefficients(p: WindParams, dtype) -> WindCoefficients:
    """The run's ``WindCoefficients`` (the operations ``coefficients`` does, in its order)."""
    row = _row(p, dtype)
    cdt, bow, stern, delta = row[0], row[1], row[2], row[3]

    def k(cdl_af):
        cdl = cdl_af * p.frontal_area / p.lateral_area
        return 0.5 * delta * (1.0 - cdl / cdt)

    beta = jnp.deg2rad(p.direction)
    cn0 = jnp.asarray(p.lateral_centroid / p.length, dtype)
    return WindCoefficients(jnp.cos(beta), jnp.sin(beta), cdt, bow, stern, k(bow), k(stern), cn0)


def relative_coefficients(p: WindParams, urw, vrw, vrw2):
    """Blendermann's C_X, C_Y, C_N at the relative wind (u_rw, v_rw), V_rw^2 = ``vrw2``: the same
    law as ``coefficients(p, -atan2(v_rw, u_rw))`` with cos(gamma) = u_rw / V_rw and
    sin(gamma) = -v_rw / V_rw (no wind: gamma = 0) instead of three trigonometric functions of
    gamma; only |gamma| = atan2(|v_rw|, u_rw) is computed (the bow/stern choice and C_N), so
    every branch is decided as there. Equal to ``coefficients`` to a few ulp."""
    return _relative(wind_coefficients(p, jnp.result_type(urw)), urw, vrw, vrw2)


def _relative(c: WindCoefficients, urw, vrw, vrw2):
    """``relative_coefficients`` with the run's coefficients ``c``."""
    abs_gamma = jnp.arctan2(jnp.abs(vrw), urw)
    still = vrw2 == 0.0
    vr = jnp.sqrt(jnp.where(still, 1.0, vrw2))
    cos_g = jnp.where(still, 1.0, urw / vr)
    sin_g = jnp.where(still, 0.0, -vrw / vr)
    bow = abs_gamma <= 0.5 * jnp.pi
    cdl_af = jnp.where(bow, c.bow, c.stern)
    sin2 = 2.0 * sin_g * cos_g  # sin(2 gamma)
    den = 1.0 - jnp.where(bow, c.k_bow, c.k_stern) * sin2 * sin2
    cx = -cdl_af * cos_g / den
    cy = c.cdt * sin_g / den
    cn = (c.cn0 - 0.18 * (abs_gamma - 0.5 * jnp.pi)) * cy
    return cx, cy, cn


def forces(p: WindParams, wind_speed, u, v, cos_psi, sin_psi):
    """Body-frame wind force and moment (3 components) [N, N, N m] at wind speed ``wind_speed``."""
    return force(wind_coefficients(p, jnp.result_type(u, wind_speed)), p, wind_speed, u, v, cos_psi, sin_psi)


def force(c: WindCoefficients, p: WindParams, wind_speed, u, v, cos_psi, sin_psi):
    """``forces`` with the run's coefficients ``c``."""
    uw = wind_speed * (c.cb * cos_psi + c.sb * sin_psi)  # V_w cos(beta - psi)
    vw = wind_speed * (c.sb * cos_psi - c.cb * sin_psi)  # V_w sin(beta - psi)
    urw, vrw = u - uw, v - vw
    vrw2 = urw * urw + vrw * vrw
    q = 0.5 * AIR_DENSITY * vrw2
    cx, cy, cn = _relative(c, urw, vrw, vrw2)
    return q * cx * p.frontal_area, q * cy * p.lateral_area, q * cn * p.lateral_area * p.length


class WindState(NamedTuple):
    """A wind's memory: its fixed ``WindCoefficients`` and the gust harmonics (``()``: none)."""

    c: WindCoefficients
    gusts: Any


class WindHeld(NamedTuple):
    """Held over a step: the wind speed [m/s] (mean + gust) and the ``WindCoefficients``."""

    speed: Any
    c: WindCoefficients


class _Wind(SeaComponent):
    """A wind kind: memory a ``WindState``, held value a ``WindHeld`` (or None); force and moment
    from Blendermann's coefficients (``force``) at the relative wind over ground."""

    section = "wind"

    def init(self, params, n, key, dt, dtype):
        return WindState(wind_coefficients(params, dtype), ())

    def forces(self, params, held, plant, cos_psi, sin_psi):
        # the air moves independently of the water: relative wind from the velocity over ground
        return force(held.c, params, held.speed, plant.u, plant.v, cos_psi, sin_psi)


@register_sea_component
class NoWind(_Wind):
    """No wind."""

    name = "none"
    active = False

    def init(self, params, n, key, dt, dtype):
        return ()

    def forces(self, params, held, plant, cos_psi, sin_psi):
        return None


@register_sea_component
class ConstantWind(_Wind):
    """A steady wind: V_w = ``speed`` [m/s] towards ``direction`` [deg], forces by Blendermann (1994).

    See the module's docstring for the coefficients C_X, C_Y, C_N and the relative wind."""

    name = "constant"

    def step(self, params, state, n, dt):
        return WindHeld(params.speed, state.c), state


@register_sea_component
class GustWind(_Wind):
    """The mean wind plus Davenport (1961) gusts along its direction: V_w(t) = V_mean + u_g(t).

    u_g = sum_i a_i cos(omega_i t + phi_i) over ``N_GUST`` logarithmic bands of the spectrum
    S(omega) = 4 kappa V^2 r^2 / (omega (1 + r^2)^(4/3)), r = omega L_r / (2 pi V) (SINTEF SIMA/SIMO
    theory manual, 4.4); band frequencies and phases from the trajectory's key at t = 0."""

    name = "gusts"

    def init(self, params, n, key, dt, dtype):
        u = uniforms(key, TAG_INIT, jnp.arange(1, 3, dtype=jnp.int32), N_GUST, dtype)
        return WindState(wind_coefficients(params, dtype), gust_init(params, u[0], u[1], dt, dtype))

    def step(self, params, state, n, dt):
        ug, gusts = gust_step(state.gusts)
        return WindHeld(params.speed + ug, state.c), state._replace(gusts=gusts)


KINDS: tuple[str, ...] = SEA_COMPONENTS["wind"].kinds()
"""The registered wind kinds: the config's choices of ``wind.kind``."""


@dataclasses.dataclass(frozen=True)
class WindSpec:
    """Structural: the wind model."""

    kind: Annotated[
        str, spec(doc="wind model: mean only, or with Davenport gusts", choices=KINDS, hidden_default=True)
    ] = "none"
