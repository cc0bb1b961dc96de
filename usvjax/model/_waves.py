"""Waves: a sea state (H_s, T_p, direction) with a JONSWAP or Pierson-Moskowitz spectrum, the
first-order wave force by the linear wave-response model and a slowly varying second-order drift.

Spectra (MSS ``LIBRARY/environment/waveSpectrum.m``, read at commit 04bf3d6c, 2026-05-12; Fossen
2021): the ITTC-modified Pierson-Moskowitz spectrum in H_s and the modal period T_0 = T_p,
S(w) = A w^-5 exp(-B w^-4), A = 487 H_s^2 / T_0^4, B = 1949 / T_0^4 (= (5/16) H_s^2 w_p^4 and
(5/4) w_p^4), and JONSWAP with the DNV normalisation, S_J(w) = (1 - 0.287 ln gamma) S_PM(w)
gamma^exp(-(w - w_p)^2 / (2 sigma^2 w_p^2)), sigma = 0.07 below w_p and 0.09 above, JONSWAP's
alpha = (5/16) H_s^2 w_p^4 / g^2 (as MSS writes it since its revision of 2025-03-11, before which it
had 0.2), gamma = 3.3 by default (``pierson_moskowitz`` is gamma = 1), so that m0 = H_s^2 / 16 for
Pierson-Moskowitz exactly and for JONSWAP up to the DNV factor. ``gamma = 0`` selects the rule of
DNV-RP-C205 (as MSS's ``waveSpectrum.m`` applies it, citing DNV-RP-C205 ed. 2025-04, amended
2026-03; sec. 3.5.5.5 in the 2007 edition), with k = T_p / sqrt(H_s) [s / sqrt(m)]: gamma = 5 for
k <= 3.6, exp(5.75 - 1.15 k) for 3.6 < k <= 5, and 1 above (``dnv_gamma``). For the sea-state
table below k = 5.00 at every code, so the rule gives gamma = 1.0005 there: a fully developed
sea is a Pierson-Moskowitz sea.

First-order force (Fossen 2011 sec. 8.2.4, the linear wave-response model): a second-order
filter h(s) = K_w s / (s^2 + 2 lambda w_0 s + w_0^2) driven by white noise, whose output y(t) is
wave-elevation-like. Driven by white noise of unit intensity, |h(jw)|^2 peaks exactly at w_0 with
value K_w^2 / (4 lambda^2 w_0^2), and the variance is (1/pi) int_0^inf |h(jw)|^2 dw =
K_w^2 / (4 lambda w_0). Peak-value convention: the wave spectrum S(w) is one-sided (m0 = int_0^inf
S dw), so the filter's spectrum that is compared with it is the one-sided density |h(jw)|^2 / pi,
whose peak is K_w^2 / (4 pi lambda^2 w_0^2). (Fossen sets K_w = 2 lambda w_0 sigma_w with
sigma_w^2 = max S, i.e. |h(j w_0)|^2 = max S without the 1/pi, and fits lambda to the spectrum's
shape by least squares.) Here w_0 = w_p, and lambda is chosen so that the one-sided peak value
equals S(w_p) and the variance equals m0 = H_s^2 / 16: lambda = m0 / (pi w_p S(w_p)) = exp(5/4) /
(5 pi A_gamma gamma), A_gamma = 1 - 0.287 ln gamma (0.2222 for Pierson-Moskowitz, 0.1024 for
JONSWAP with gamma = 3.3, close to Fossen's fitted lambda ~ 0.1; with the DNV-normalised JONSWAP's
own variance, 0.24 % above H_s^2 / 16 at gamma = 3.3, it would be 0.1027), K_w = sqrt(4 lambda w_p m0).
The filter is integrated exactly (transition matrix and the exact noise covariance of one step)
and held over each step. The force on the hull is G. I. Taylor's long-wave formula (the force on a
body small against the wave length is (rho V + A) times the fluid acceleration; WikiWaves, "Long
Wavelength Approximations"), at the peak frequency, with the wave from ``direction``
(towards, earth frame) at encounter angle chi = beta - psi:

    X_1 = m_11 w_p^2 y cos chi,  Y_1 = m_22 w_p^2 y sin chi,
    N_1 = m_22 w_p^2 (k_p L^2 / 12) y_q sin chi cos chi     (k_p = w_p^2 / g, a uniform strip),

y_q = K_w w_0 x the quadrature (90 deg) output of the same filter. Drift: the mean drift force per
unit length of a body reflecting a fraction R^2 of the incident energy is R^2 rho g a^2 / 2 for a
regular wave of amplitude a (WikiWaves, "Wave Drift Forces", the 2-D mean drift force); with the
slowly varying squared envelope A^2(t) = y^2 + y_q^2 of the narrow-band filter output in place of
a^2 (Newman's approximation: E[A^2] = 2 m0), X_2 = R^2 rho g A^2 / 2 * B cos chi and
Y_2 = R^2 rho g A^2 / 2 * L sin chi, R^2 = ``drift_coefficient``.

What this model cannot represent without the vessel's RAOs / force transfer functions and drift
QTFs: the frequency dependence of the force (one gain at w_p, exact only for waves much longer
than the hull), diffraction and radiation, the encounter frequency (forward speed), short-crested
(spread) seas, and the drift coefficient itself.

Sea-state codes (``sea_state`` >= 0, traced): H_s the middle of the WMO sea-state code's band
(0: 0, 1: 0-0.1, 2: 0.1-0.5, 3: 0.5-1.25, 4: 1.25-2.5, 5: 2.5-4, 6: 4-6, 7: 6-9, 8: 9-14, 9: over
14 m; Tupper, *Introduction to Naval Architecture*, Table 5.4), T_p that of a fully developed
Pierson-Moskowitz sea of that H_s (S = alpha g^2 w^-5 exp(-beta (g / (U w))^4), alpha = 8.1e-3,
beta = 0.74; Pierson & Moskowitz 1964: H_s = 2 sqrt(alpha/beta) U^2 / g, w_p = (4 beta / 5)^(1/4)
g / U, so T_p = 5.00 sqrt(H_s)).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Annotated, Any, NamedTuple, cast

import jax
import jax.numpy as jnp
import numpy as np

from ..fields import finite, non_negative_finite, positive_finite, spec
from ._environment import SEA_COMPONENTS, SeaComponent, register_sea_component, table_row

G, RHO = 9.81, 1025.0

_PM_ALPHA, _PM_BETA = 8.1e-3, 0.74
TP_PER_SQRT_HS = 2 * math.pi / ((4 * _PM_BETA / 5) ** 0.25 * math.sqrt(2 * G * math.sqrt(_PM_ALPHA / _PM_BETA)))
"""T_p / sqrt(H_s) [s/sqrt(m)] of a fully developed Pierson-Moskowitz sea (5.00)."""
WMO_HS = np.array([0.0, 0.05, 0.3, 0.875, 1.875, 3.25, 5.0, 7.5, 11.5, 14.0])
SEA_STATES = np.stack([WMO_HS, np.maximum(TP_PER_SQRT_HS * np.sqrt(WMO_HS), 1.0)], axis=-1)
"""(H_s [m], T_p [s]) of WMO sea-state codes 0..9 (code 0: calm, T_p = 1 s unused)."""


def _sea_state(v):
    return (
        None
        if v == -1 or (float(v).is_integer() and 0 <= v < len(SEA_STATES))
        else (f"must be -1 (use hs, tp) or a WMO sea-state code 0..{len(SEA_STATES) - 1}")
    )


_sea_state.text = f"-1 or 0 .. {len(SEA_STATES) - 1} (whole)"  # type: ignore[attr-defined]  # fields.check_text


def _gamma(v):
    return None if v == 0.0 or 1.0 <= v <= 7.0 else "must be 0 (DNV-RP-C205's rule) or in [1, 7] (JONSWAP's range)"


_gamma.text = "0 (DNV-RP-C205 rule) or 1 .. 7"  # type: ignore[attr-defined]  # read by fields.check_text


def _s(check, unit, doc):
    return spec(check, unit, doc, hidden_default=True)


class WaveParams(NamedTuple):
    """Traced wave numbers (``[waves]``). The hull's defaults are the paper vessel's (its m11, m22;
    length and beam assumed: the paper gives none)."""

    hs: Annotated[float, _s(non_negative_finite, "m", "significant wave height H_s = 4 sqrt(m0)")] = 1.0
    tp: Annotated[float, _s(positive_finite, "s", "peak period T_p")] = 5.0
    direction: Annotated[float, _s(finite, "deg", "direction the waves travel towards, earth frame (0: +x)")] = 0.0
    gamma: Annotated[float, _s(_gamma, "", "JONSWAP peak enhancement factor (0: DNV-RP-C205's rule)")] = 3.3
    sea_state: Annotated[float, _s(_sea_state, "", "WMO sea-state code 0..9 (sets hs, tp), -1: hs, tp as given")] = -1.0
    drift_coefficient: Annotated[float, _s(non_negative_finite, "", "R^2, reflected energy fraction (drift)")] = 0.1
    mass_surge: Annotated[float, _s(positive_finite, "kg", "m11 (with added mass) of the first-order force")] = 200.0
    mass_sway: Annotated[float, _s(positive_finite, "kg", "m22 (with added mass) of the first-order force")] = 250.0
    length: Annotated[float, _s(positive_finite, "m", "hull length L (yaw moment, drift)")] = 3.0
    beam: Annotated[float, _s(positive_finite, "m", "hull beam B (drift)")] = 1.0


def dnv_gamma(hs, tp):
    """DNV-RP-C205's peak enhancement factor of JONSWAP for (H_s [m], T_p [s]) (module docstring;
    as MSS ``waveSpectrum.m`` computes it): k = T_p / sqrt(H_s), gamma = 5 (k <= 3.6),
    exp(5.75 - 1.15 k) (3.6 < k <= 5), 1 (k > 5; also H_s = 0). NumPy or JAX."""
    xp = jnp if isinstance(hs, jnp.ndarray) or isinstance(tp, jnp.ndarray) else np
    k = tp / xp.sqrt(xp.where(hs > 0, hs, 1.0))
    return xp.where(hs > 0, xp.where(k <= 3.6, 5.0, xp.where(k <= 5.0, xp.exp(5.75 - 1.15 * k), 1.0)), 1.0)


def spectrum(hs, tp, gamma, omega):
    """JONSWAP (DNV-normalised; gamma = 1: ITTC Pierson-Moskowitz) S(omega) [m^2 s] (NumPy or JAX)."""
    xp = jnp if isinstance(omega, jnp.ndarray) else np
    wp = 2 * np.pi / tp
    pm = (5.0 / 16.0) * hs**2 * wp**4 * omega**-5.0 * xp.exp(-1.25 * (wp / omega) ** 4)
    sigma = xp.where(omega < wp, 0.07, 0.09)
    peak = gamma ** xp.exp(-((omega - wp) ** 2) / (2.0 * sigma**2 * wp**2))
    return (1.0 - 0.287 * xp.log(gamma)) * pm * peak


def sea(kind: str, p: WaveParams):
    """(H_s, w_p, lambda, K_w) of the sea state: from the table when ``sea_state`` >= 0."""
    row = table_row(SEA_STATES, p.sea_state, jnp.result_type(p.hs))
    use = p.sea_state >= 0
    hs, tp = jnp.where(use, row[0], p.hs), jnp.where(use, row[1], p.tp)
    gamma = cast("_Waves", SEA_COMPONENTS["waves"].kind(kind)()).peak_enhancement(p, hs, tp)
    wp = 2.0 * jnp.pi / tp
    lam = math.exp(1.25) / (5.0 * jnp.pi * (1.0 - 0.287 * jnp.log(gamma)) * gamma)
    kw = jnp.sqrt(4.0 * lam * wp * hs * hs / 16.0)
    return hs, wp, lam, kw


def transition(w0, lam, dt):
    """Exact one-step transition Phi (2x2) of x'' + 2 lam w0 x' + w0^2 x = n (unit white noise)
    and the Cholesky factor of its step noise covariance Q = P - Phi P Phi^T, P = diag(1/(4 lam
    w0^3), 1/(4 lam w0)) (the stationary covariance)."""
    a = lam * w0
    wd = w0 * jnp.sqrt(1.0 - lam * lam)
    e = jnp.exp(-a * dt)
    c, s = jnp.cos(wd * dt), jnp.sin(wd * dt)
    phi = e * jnp.array([[c + a / wd * s, s / wd], [-(w0 * w0 / wd) * s, c - a / wd * s]])
    p1, p2 = 1.0 / (4.0 * lam * w0**3), 1.0 / (4.0 * lam * w0)
    q11 = p1 - (phi[0, 0] ** 2 * p1 + phi[0, 1] ** 2 * p2)
    q12 = -(phi[0, 0] * phi[1, 0] * p1 + phi[0, 1] * phi[1, 1] * p2)
    q22 = p2 - (phi[1, 0] ** 2 * p1 + phi[1, 1] ** 2 * p2)
    l11 = jnp.sqrt(jnp.maximum(q11, 0.0))
    l21 = jnp.where(l11 > 0, q12 / jnp.where(l11 > 0, l11, 1.0), 0.0)
    l22 = jnp.sqrt(jnp.maximum(q22 - l21 * l21, 0.0))
    return phi, (l11, l21, l22), (p1, p2)


class WaveCoefficients(NamedTuple):
    """The numbers of the wave filter and of the force that stay fixed over a run, computed once
    at t = 0 (``coefficients``) instead of at every step and RK4 stage: w_0, K_w, the transition
    Phi (2x2) and its noise factor (l11, l21, l22), (cos, sin) of the wave direction, and the
    force gains m11 w_p^2, m22 w_p^2, m22 w_p^2 k_p L^2 / 12 and R^2 rho g / 2."""

    w0: jnp.ndarray
    kw: jnp.ndarray
    phi: jnp.ndarray
    chol: tuple
    cb: jnp.ndarray
    sb: jnp.ndarray
    surge: jnp.ndarray
    sway: jnp.ndarray
    yaw: jnp.ndarray
    drift: Any


class WaveState(NamedTuple):
    """A wave spectrum's memory: the filter state (x, x') (2,) and its fixed ``WaveCoefficients``."""

    x: jnp.ndarray
    c: WaveCoefficients


class WaveHeld(NamedTuple):
    """Held over a step: the filter outputs (y, y_q) (2,) [m] and the ``WaveCoefficients``."""

    y: jnp.ndarray
    c: WaveCoefficients


def coefficients(kind: str, p: WaveParams, dt) -> WaveCoefficients:
    """The run's ``WaveCoefficients`` of ``kind`` at step ``dt`` [s]; every number as ``step`` and
    ``forces`` compute it (the same operations in the same order)."""
    _, w0, lam, kw = sea(kind, p)
    phi, chol, _ = transition(w0, lam, dt)
    beta = jnp.deg2rad(p.direction)
    w2 = w0 * w0
    k = w2 / G
    surge, sway = p.mass_surge * w2, p.mass_sway * w2
    yaw = sway * (k * p.length**2 / 12.0)
    drift = 0.5 * p.drift_coefficient * RHO * G
    return WaveCoefficients(w0, kw, phi, chol, jnp.cos(beta), jnp.sin(beta), surge, sway, yaw, drift)


def init(kind: str, p: WaveParams, n0, n1, dt, dtype):
    """The filter state (x, x') at t = 0, drawn from its stationary law (zeros without waves)."""
    return SEA_COMPONENTS["waves"].kind(kind)().init(p, (n0, n1), None, dt, dtype).x


def advance(c: WaveCoefficients, x, n0, n1):
    """``((y, y_q) held over the step [m], the filter state one step on)`` from two normals."""
    l11, l21, l22 = c.chol
    held = jnp.stack([c.kw * x[1], c.kw * c.w0 * x[0]])
    new = c.phi @ x + jnp.stack([l11 * n0, l21 * n0 + l22 * n1])
    return held, new.astype(x.dtype)


def step(kind: str, p: WaveParams, x, n0, n1, dt):
    """``((y, y_q) held over the step [m], the filter state one step on)``."""
    return advance(coefficients(kind, p, dt), x, n0, n1)


def force(c: WaveCoefficients, p: WaveParams, y2, cos_psi, sin_psi):
    """First-order plus drift force and moment in the body frame (3 components) [N, N, N m] at
    the held outputs ``y2`` = (y, y_q), with the run's coefficients ``c``."""
    cc = c.cb * cos_psi + c.sb * sin_psi  # cos(beta - psi)
    sc = c.sb * cos_psi - c.cb * sin_psi  # sin(beta - psi)
    y, yq = y2[0], y2[1]
    drift = c.drift * (y * y + yq * yq)
    x = c.surge * y * cc + drift * p.beam * cc
    yy = c.sway * y * sc + drift * p.length * sc
    n = c.yaw * yq * sc * cc
    return x, yy, n


def forces(kind: str, p: WaveParams, held, cos_psi, sin_psi):
    """First-order plus drift force and moment in the body frame (3 components) [N, N, N m]."""
    return force(coefficients(kind, p, 0.0), p, held, cos_psi, sin_psi)


class _Waves(SeaComponent):
    """A wave kind: memory the filter state (x, x') (2,), held value the filter outputs (y, y_q)
    (2,) [m] (or None), force the first-order plus drift force (``forces``)."""

    section = "waves"

    def peak_enhancement(self, p: WaveParams, hs, tp):
        """JONSWAP's gamma of this spectrum at (H_s, T_p) (1: Pierson-Moskowitz)."""
        return 1.0

    def init(self, params, n, key, dt, dtype):
        return jnp.zeros((2,), dtype)


@register_sea_component
class NoWaves(_Waves):
    """No waves."""

    name = "none"
    active = False


class _Spectrum(_Waves):
    """A wave spectrum realised by the linear wave-response filter (module docstring)."""

    uses_noise = True

    def init(self, params, n, key, dt, dtype):
        _, w0, lam, _ = sea(self.name, params)
        _, _, (p1, p2) = transition(w0, lam, dt)
        x = jnp.stack([jnp.sqrt(p1) * n[0], jnp.sqrt(p2) * n[1]]).astype(dtype)
        c = jax.tree.map(jnp.asarray, coefficients(self.name, params, dt))
        return WaveState(x, c)

    def step(self, params, state, n, dt):
        y2, x = advance(state.c, state.x, n[0], n[1])
        return WaveHeld(y2, state.c), WaveState(x, state.c)

    def forces(self, params, held, plant, cos_psi, sin_psi):
        return force(held.c, params, held.y, cos_psi, sin_psi)


@register_sea_component
class Jonswap(_Spectrum):
    """JONSWAP spectrum (DNV normalisation) with peak enhancement ``gamma`` (0: DNV-RP-C205's rule):
    S_J(w) = (1 - 0.287 ln gamma) S_PM(w) gamma^exp(-(w - w_p)^2 / (2 sigma^2 w_p^2)).

    Realised by the linear wave-response filter fitted to the spectrum's peak value and variance
    (Fossen 2011 sec. 8.2.4); see the module's docstring for the force."""

    name = "jonswap"

    def peak_enhancement(self, p: WaveParams, hs, tp):
        return jnp.where(p.gamma == 0.0, dnv_gamma(hs, tp), p.gamma)  # 0: DNV-RP-C205's rule


@register_sea_component
class PiersonMoskowitz(_Spectrum):
    """ITTC-modified Pierson-Moskowitz spectrum: S(w) = A w^-5 exp(-B w^-4), A = 487 H_s^2 / T_0^4,
    B = 1949 / T_0^4 (MSS ``waveSpectrum.m``; JONSWAP with gamma = 1)."""

    name = "pierson_moskowitz"


KINDS: tuple[str, ...] = SEA_COMPONENTS["waves"].kinds()
"""The registered wave kinds: the config's choices of ``waves.kind``."""


@dataclasses.dataclass(frozen=True)
class WaveSpec:
    """Structural: the wave spectrum (``none``: no waves)."""

    kind: Annotated[str, spec(doc="wave spectrum", choices=KINDS, hidden_default=True)] = "none"
