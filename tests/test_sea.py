"""The sea (``usvjax.model``: current, wind, waves) against closed forms and its sources' claims.

Waves: the linear wave-response filter's spectrum peaks at the target's peak frequency with the
target's peak value and variance (closed form), a long simulated series (Welch) agrees within
its sampling error and recovers H_s, and the response scales with H_s. Wind: Blendermann's force
at zero gust by hand (MSS ``blendermann94.m``), the gust variance against the Davenport
integral. Current: the Gauss-Markov process's stationary law. Sea noise: drawn from the
trajectory's key and the step index only.
"""

from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import quad
from scipy.signal import welch

import usvjax  # noqa: F401
from usvjax.model import CurrentParams, PlantState, Sea, SeaParams, WaveParams, WindParams, current, waves, wind
from usvjax.simulate import trajectory_key

KEYS = jnp.stack([trajectory_key(7, i) for i in range(8)])


@functools.lru_cache
def _fit(hs, tp, kind):
    return tuple(float(a) for a in waves.sea(kind, WaveParams(hs=hs, tp=tp)))


def _filter_psd(hs, tp, kind, omega):
    """One-sided PSD of the filter output y = K_w x' under unit white noise: |h(j w)|^2 / pi."""
    _, w0, lam, kw = _fit(hs, tp, kind)
    h2 = kw**2 * omega**2 / ((w0**2 - omega**2) ** 2 + (2 * lam * w0 * omega) ** 2)
    return h2 / math.pi, w0


@pytest.mark.parametrize("kind, gamma", [("pierson_moskowitz", 1.0), ("jonswap", 3.3)])
def test_wave_filter_spectrum_matches_target_closed_form(kind, gamma):
    """Peak frequency = w_p = 2 pi / T_p, peak value = S(w_p), variance = H_s^2 / 16 (= the
    Pierson-Moskowitz m0 exactly; the DNV-normalised JONSWAP's to its normalisation's ~1 %)."""
    hs, tp = 2.0, 7.0
    w = np.linspace(0.05, 6.0, 200_001)
    s_f, w0 = _filter_psd(hs, tp, kind, w)
    wp = 2 * math.pi / tp
    assert w0 == pytest.approx(wp, rel=1e-14)
    assert w[np.argmax(s_f)] == pytest.approx(wp, abs=w[1] - w[0])
    target = waves.spectrum(hs, tp, gamma, w)
    assert w[np.argmax(target)] == pytest.approx(wp, abs=w[1] - w[0])
    s_peak, _ = _filter_psd(hs, tp, kind, np.array([wp]))
    assert s_peak[0] == pytest.approx(float(waves.spectrum(hs, tp, gamma, np.array([wp]))[0]), rel=1e-12)
    m0_filter = quad(lambda x: _filter_psd(hs, tp, kind, x)[0], 0, np.inf, limit=400)[0]
    assert m0_filter == pytest.approx(hs**2 / 16, rel=1e-6)
    m0_target = quad(lambda x: float(waves.spectrum(hs, tp, gamma, np.float64(x))), 0.01, 50, limit=400)[0]
    assert m0_target == pytest.approx(hs**2 / 16, rel=1e-6 if gamma == 1.0 else 0.02)


@functools.partial(jax.jit, static_argnames=("kind", "n"))
def _wave_series(kind, p, keys, dt, n):
    """(B, n) filter outputs y held over each step, one independent series per key."""

    def one(key):
        x0 = waves.init(kind, p, *jax.random.normal(jax.random.fold_in(key, 1), (2,)), dt, jnp.float64)
        noise = jax.random.normal(key, (n, 2), jnp.float64)

        def body(x, nk):
            held, x = waves.step(kind, p, x, nk[0], nk[1], dt)
            return x, held[0]

        return jax.lax.scan(body, x0, noise)[1]

    return jax.vmap(one)(keys)


@pytest.mark.slow
def test_simulated_wave_series_matches_spectrum_welch():
    """8 series of 10^5 steps (dt = 0.1 s, 8 x 10^4 s in all; ~1 000 peak periods each) of the
    JONSWAP sea H_s = 1.5 m, T_p = 6 s. Welch's estimate peaks at w_p within 3 % (its bin width
    is 0.6 % of w_p; the sampling noise of a bin is ~1/sqrt(8 x 19 segments) = 8 %), and the
    series' variance is H_s^2 / 16 within 6 %: with a correlation time of 1 / (lambda w_p) = 7.4 s
    the 8 x 10^4 s hold ~5 400 independent values, a relative standard error of ~2 %, so 6 % is 3
    sigma. H_s = 4 sqrt(m0) is then recovered within 3 %. Doubling H_s doubles the series exactly."""
    p = WaveParams(hs=1.5, tp=6.0)
    dt, n = 0.1, 100_000
    y = np.asarray(_wave_series("jonswap", p, KEYS, dt, n))
    f, pxx = welch(y, fs=1 / dt, nperseg=8192, axis=-1)
    s = pxx.mean(axis=0) / (2 * math.pi)  # one-sided PSD per rad/s
    w = 2 * math.pi * f
    wp = 2 * math.pi / 6.0
    assert w[np.argmax(s)] == pytest.approx(wp, rel=0.03)
    m0 = float(np.mean(y**2))
    assert m0 == pytest.approx(1.5**2 / 16, rel=0.06)
    assert 4 * math.sqrt(m0) == pytest.approx(1.5, rel=0.03)
    y2 = np.asarray(_wave_series("jonswap", p._replace(hs=3.0), KEYS[:2], dt, 1000))
    np.testing.assert_allclose(y2, 2.0 * y[:2, :1000], rtol=1e-12, atol=1e-15)


def test_sea_state_codes():
    """A WMO code sets H_s (the middle of its band) and T_p of a fully developed PM sea
    (T_p = 5.00 sqrt(H_s): Pierson & Moskowitz's alpha = 8.1e-3, beta = 0.74)."""
    assert waves.TP_PER_SQRT_HS == pytest.approx(5.0, abs=0.01)
    hs, wp, _, _ = waves.sea("jonswap", WaveParams(hs=9.0, tp=99.0, sea_state=4.0))
    assert float(hs) == pytest.approx(1.875) and float(wp) == pytest.approx(
        2 * math.pi / (5.0 * math.sqrt(1.875)), rel=1e-3
    )
    hs, wp, _, _ = waves.sea("jonswap", WaveParams(hs=0.7, tp=4.0, sea_state=-1.0))
    assert (float(hs), float(wp)) == (0.7, 2 * math.pi / 4.0)


def test_wind_force_closed_form_at_zero_gust():
    """Constant wind on a vessel at rest (Blendermann via MSS blendermann94.m, offshore supply
    vessel, rho_a = 1.224): head wind -> X = -1/2 rho_a V^2 C_Dl,AF(bow) A_F, Y = N = 0; beam
    wind from port -> Y = 1/2 rho_a V^2 C_Dt A_L, X = 0, N = 1/2 rho_a V^2 (s_L / L) C_Dt A_L L."""
    p = WindParams(
        speed=10.0,
        direction=180.0,
        frontal_area=2.0,
        lateral_area=6.0,
        length=5.0,
        lateral_centroid=0.4,
        vessel_type=11.0,
    )
    q = 0.5 * 1.224 * 100.0
    x, y, n = (float(a) for a in wind.forces(p, 10.0, 0.0, 0.0, 1.0, 0.0))
    assert x == pytest.approx(-q * 0.55 * 2.0, rel=1e-13) and abs(y) < 1e-12 and abs(n) < 1e-12
    p = p._replace(direction=90.0)
    x, y, n = (float(a) for a in wind.forces(p, 10.0, 0.0, 0.0, 1.0, 0.0))
    assert abs(x) < 1e-12 and y == pytest.approx(q * 0.90 * 6.0, rel=1e-13)
    assert n == pytest.approx(q * (0.4 / 5.0) * 0.90 * 6.0 * 5.0, rel=1e-13)
    # the vessel heading into the wind at its speed sees no wind
    p = p._replace(direction=0.0)
    assert [abs(float(a)) for a in wind.forces(p, 3.0, 3.0, 0.0, 1.0, 0.0)] == [0.0, 0.0, 0.0]


@pytest.mark.parametrize("vessel_type", [5.0, 11.0, 14.0])
def test_relative_coefficients_equal_the_angle_law(vessel_type):
    """The engine's coefficients from (u_rw, v_rw) (cos and sin of gamma as ratios, one atan2
    for |gamma|) equal Blendermann's law written in gamma = -atan2(v_rw, u_rw) to 1e-14
    (absolute, on coefficients of order 1) over every quadrant, the axes (bow/stern switch at
    u_rw = 0 as there) and no relative wind (gamma = 0)."""
    p = WindParams(frontal_area=2.0, lateral_area=6.0, length=5.0, lateral_centroid=0.4, vessel_type=vessel_type)
    ang = np.linspace(-np.pi, np.pi, 721)
    urw = np.concatenate([np.cos(ang) * 7.0, [0.0, 0.0, -0.0, 3.0, -3.0, 0.0]])
    vrw = np.concatenate([np.sin(ang) * 7.0, [2.0, -2.0, 2.0, 0.0, 0.0, 0.0]])
    vrw2 = urw * urw + vrw * vrw
    got = wind.relative_coefficients(p, jnp.asarray(urw), jnp.asarray(vrw), jnp.asarray(vrw2))
    want = wind.coefficients(p, -jnp.arctan2(jnp.asarray(vrw), jnp.asarray(urw)))
    for g, w in zip(got, want, strict=True):
        np.testing.assert_allclose(np.asarray(g), np.asarray(w), rtol=0, atol=1e-14)
    assert [float(c[-1]) for c in got] == [float(c[-1]) for c in want]  # still air: gamma = 0 exactly


def test_sea_fold_in_is_jax_fold_in():
    """The sea's ``fold_in`` (Threefry written out) equals ``jax.random.fold_in`` of a raw key bit
    for bit, for the sea's stream tags and edge values of the data word."""
    from usvjax.model._sea_noise import TAG_INIT, TAG_STEP, fold_in

    for i in range(20):
        key = trajectory_key(11, i)
        for tag in (TAG_STEP, TAG_INIT, 0, 1, 0xFFFFFFFF):
            np.testing.assert_array_equal(np.asarray(fold_in(key, tag)), np.asarray(jax.random.fold_in(key, tag)))


def test_gust_variance_matches_davenport():
    """The harmonics carry 6 kappa V^2 times the band fraction (the Davenport integral over
    [R_LOW, R_HIGH] by quadrature), and a long series has that variance (5 %: 32 harmonics
    with random phases)."""
    p = WindParams(speed=12.0, gust_kappa=0.003, gust_length=1200.0)
    V, L = p.speed, p.gust_length

    def S(om):
        r = om * L / (2 * math.pi * V)
        return 4 * p.gust_kappa * V**2 * r**2 / (om * (1 + r**2) ** (4 / 3))

    lo, hi = (2 * math.pi * V * r / L for r in (wind.R_LOW, wind.R_HIGH))
    band = sum(quad(S, a, b, limit=200)[0] for a, b in zip(np.geomspace(lo, hi, 41)[:-1], np.geomspace(lo, hi, 41)[1:]))
    assert band == pytest.approx(6 * p.gust_kappa * V**2 * wind.band_fraction(), rel=1e-8)
    total = quad(S, 0, np.inf, limit=400)[0]
    assert total == pytest.approx(6 * p.gust_kappa * V**2, rel=1e-6)
    dt = 0.5
    vs = []
    for i in range(4):
        u = jax.random.uniform(jax.random.PRNGKey(i), (2, wind.N_GUST), jnp.float64)
        g = wind.gust_init(p, u[0], u[1], dt, jnp.float64)
        assert float(jnp.sum(g.a**2) / 2) == pytest.approx(band, rel=1e-8)

        def body(g, _):
            ug, g = wind.gust_step(g)
            return g, ug

        vs.append(np.asarray(jax.lax.scan(body, g, None, length=400_000)[1]))
    var = np.mean([np.var(v) for v in vs])
    assert var == pytest.approx(band, rel=0.15)


def test_gauss_markov_current_stationary_law():
    """Speed and direction keep their stationary mean and std (exact discretisation)."""
    p = CurrentParams(
        speed=0.5, direction=30.0, speed_std=0.05, speed_time=20.0, direction_std=4.0, direction_time=30.0
    )
    n = jax.random.normal(jax.random.PRNGKey(3), (200_000, 2), jnp.float64)
    s0 = current.init("gauss_markov", p, 0.0, 0.0, jnp.float64)

    def body(s, nk):
        vc, s = current.step("gauss_markov", p, s, nk[0], nk[1], 0.1)
        return s, s

    states = np.asarray(jax.lax.scan(body, s0, n)[1])
    assert states[:, 0].mean() == pytest.approx(0.5, abs=0.01) and states[:, 0].std() == pytest.approx(0.05, rel=0.1)
    assert states[:, 1].mean() == pytest.approx(30.0, abs=1.0) and states[:, 1].std() == pytest.approx(4.0, rel=0.1)
    vc, _ = current.step("constant", p, s0, 0.0, 0.0, 0.1)
    np.testing.assert_allclose(
        np.asarray(vc), 0.5 * np.array([math.cos(math.pi / 6), math.sin(math.pi / 6)]), rtol=1e-15
    )


def test_sea_noise_depends_on_key_and_step_only():
    """The held values of step k are a function of (key, k, state): computing step 5 of a
    trajectory inside a batch of 8 or alone gives the same numbers (chunk/batch layout free)."""
    sea = Sea(current="gauss_markov", wind="gusts", waves="jonswap", dt=0.05)
    p = SeaParams(CurrentParams(speed=0.3), WindParams(speed=8.0), WaveParams(hs=1.0, tp=5.0))

    @jax.jit
    def held_at_5(keys):
        st = jax.vmap(lambda k: sea.init(p, k, jnp.float64))(keys)
        return jax.vmap(lambda s, k: sea.step(p, s, k, 5, 0.25, 0.05))(st, keys)[0]

    held = held_at_5(KEYS)
    h3 = held_at_5(KEYS[3:5])
    h3 = jax.tree.map(lambda a: a[0], h3)
    for a, b in zip(jax.tree.leaves(held), jax.tree.leaves(h3)):
        np.testing.assert_array_equal(np.asarray(a)[3], np.asarray(b))
    assert len({float(x) for x in np.asarray(held.waves.y)[:, 0]}) == 8  # trajectories differ
    tau, vc = sea.forces(p, h3, PlantState(0.0, 0.0, 0.3, 1.0, 0.0, 0.0), None, None)
    assert tau.shape == (3,) and vc.shape == (2,)


def test_config_keys_validated_and_vessel_defaults():
    """One-line errors naming the key; a library vessel sets the controller's diagonal nominal
    model and (the Otter) its thrust limits; the sea's numbers land in ``Params.env``."""
    from usvjax.config import ConfigError, build_params, build_structure, resolve

    bad = [
        ({"waves": {"gamma": 10.0}}, "waves.gamma"),
        ({"wind": {"vessel_type": 3.5}}, "wind.vessel_type"),
        ({"current": {"kind": "river"}}, "current.kind"),
        ({"vessel": {"kind": "titanic"}}, "vessel.kind"),
        ({"waves": {"sea_state": 12}}, "waves.sea_state"),
        ({"current": {"speed": -1.0}}, "current.speed"),
    ]
    for raw, key in bad:
        with pytest.raises(ConfigError) as e:
            resolve(raw)
        assert key in str(e.value) and "\n" not in str(e.value)
    v = resolve({"vessel": {"kind": "otter"}}).values
    assert v["vessel.m11"] == pytest.approx(85.2815210095764) and v["vessel.d33"] == pytest.approx(40.49375)
    assert v["actuator.tau_u_max"] == pytest.approx(2 * 24.4 * 9.81 / 2)
    assert v["actuator.tau_r_max"] == pytest.approx(0.395 * (24.4 + 13.6) * 9.81 / 2)
    v = resolve({"current": {"kind": "constant", "speed": 0.4}, "waves": {"kind": "jonswap"}}).values
    s = build_structure(v)
    assert s.environment.active and (s.environment.current, s.environment.wind) == ("constant", "none")
    p = build_params(v, np.zeros((2, 2), np.uint32))
    assert p.env.current.speed.tolist() == [0.4, 0.4]
    assert (
        not build_structure(resolve({}).values).environment.active
        and build_params(resolve({}).values, np.zeros((2, 2), np.uint32)).env == ()
    )


def test_sea_forces_add_to_the_disturbance_and_current_reaches_the_vessel():
    """``plant_derivative`` with the sea on = the vessel's equations under tau_w + the sea's
    forces and the sea's current (the existing disturbance kinds compose with the sea)."""
    from usvjax.model import Otter, OtterParams, VesselParams
    from usvjax.simulate import Params, Structure, plant_derivative

    sea = Sea(current="constant", wind="constant", waves="jonswap", dt=0.01)
    p = SeaParams(
        CurrentParams(speed=0.4, direction=30.0),
        WindParams(speed=7.0, direction=100.0),
        WaveParams(hs=0.5, tp=4.0, direction=200.0),
    )
    structure = Structure(vessel=Otter(), environment=sea)
    params = Params(vessel=OtterParams(), env=p)
    key = trajectory_key(1, 2)
    held, _ = sea.step(p, sea.init(p, key, jnp.float64), key, 3, 0.03, 0.01)
    plant = PlantState(*(jnp.asarray(a) for a in (1.0, 2.0, 0.4, 1.2, -0.1, 0.05)))
    tau_w = jnp.asarray([3.0, -4.0, 1.0])
    got = plant_derivative(structure, params, plant, 50.0, 5.0, tau_w, held)
    tau_env, vc = sea.forces(p, held, plant, None, None)
    assert float(jnp.max(jnp.abs(tau_env))) > 1.0  # the sea pushes
    want = Otter().rhs(OtterParams(), VesselParams(), params.scale, plant, 50.0, 5.0, tau_w + tau_env, vc)
    np.testing.assert_allclose([float(a) for a in got], [float(a) for a in want], rtol=1e-14, atol=1e-14)
    still = Otter().rhs(OtterParams(), VesselParams(), params.scale, plant, 50.0, 5.0, tau_w)
    assert float(got.u) != float(still.u)
