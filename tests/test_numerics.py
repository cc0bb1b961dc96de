"""``usvjax.numerics``: the polynomial sin/cos in jnp, and ``simulation.trig`` in the engine."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from usvjax.numerics import LIMIT, sincos_libm, sincos_of, sincos_poly


def _ulps(y, ref):
    """|y - ref| in units of the float64 spacing at ref (ref in extended precision)."""
    sp = np.spacing(np.abs(ref.astype(np.float64))).astype(np.longdouble)
    return np.asarray(np.abs((np.asarray(y).astype(np.longdouble) - ref) / sp), np.float64)


def _arguments():
    rng = np.random.default_rng(11)
    n = np.arange(-(2**20) + 1, 2**20, 97, dtype=np.int64)
    near = (n.astype(np.longdouble) * np.arccos(np.longdouble(0))).astype(np.float64)  # ~ n pi/2
    near = np.concatenate([near, np.nextafter(near, np.inf), np.nextafter(near, -np.inf)])
    return np.concatenate(
        [
            rng.uniform(-np.pi, np.pi, 200_000),
            rng.uniform(-LIMIT, LIMIT, 200_000),
            np.exp(rng.uniform(np.log(1e-300), np.log(LIMIT), 200_000)) * rng.choice([-1.0, 1.0], 200_000),
            near[np.abs(near) <= LIMIT],
            [0.0, -0.0, np.pi / 4, -np.pi / 4, LIMIT, -LIMIT, 5e-324],
        ]
    )


@pytest.mark.skipif(np.finfo(np.longdouble).nmant < 60, reason="needs x87 extended precision")
def test_polynomial_sincos_is_within_one_ulp_of_sinl_cosl():
    """Against sinl/cosl (64-bit mantissa) over |x| <= 2^20 pi/2, incl. arguments next to
    multiples of pi/2 (where the reduction cancels most bits), tiny and subnormal ones."""
    x = _arguments()
    s, c = jax.jit(sincos_poly)(jnp.asarray(x))
    xl = x.astype(np.longdouble)
    assert np.max(_ulps(s, np.sin(xl))) <= 1.0
    assert np.max(_ulps(c, np.cos(xl))) <= 1.0
    # it is not the platform's function: some last bits differ (else the option would be moot)
    s_libm, _ = jax.jit(sincos_libm)(jnp.asarray(x))
    assert 0 < np.mean(np.asarray(s) != np.asarray(s_libm)) < 0.2


def test_polynomial_sincos_is_differentiable():
    """jax.grad through it gives cos / -sin (the worst-case search and the Lyapunov check
    differentiate through the step), to a few ulp."""
    x = jnp.linspace(-7.0, 7.0, 1001)
    ds = jax.vmap(jax.grad(lambda a: sincos_poly(a)[0]))(x)
    dc = jax.vmap(jax.grad(lambda a: sincos_poly(a)[1]))(x)
    np.testing.assert_allclose(ds, np.cos(np.asarray(x)), rtol=0, atol=1e-15)
    np.testing.assert_allclose(dc, -np.sin(np.asarray(x)), rtol=0, atol=1e-15)


def test_sincos_of_names_both():
    assert sincos_of("libm") is sincos_libm and sincos_of("polynomial") is sincos_poly


def test_engine_with_polynomial_trig_equals_libm_to_rounding():
    """The closed loop with ``trig = "polynomial"`` against the default, same keys: a 40 s run
    from a 2 rad heading offset (so the heading sweeps through several quadrants, where the two
    functions differ in last bits): every statistic equal to 1e-12 relative, and not all equal
    (the polynomial really is in the program)."""
    from usvjax.batch import run, trajectory_keys
    from usvjax.metrics import MetricParams, TrackingError
    from usvjax.simulate import Params, Structure

    B = 4
    base = Structure(duration=40.0)
    p = jax.tree.map(lambda a: np.full(B, a, dtype=np.float64), Params(observer=MetricParams()))
    p = p._replace(
        key=trajectory_keys(3, np.arange(B)),
        initial=p.initial._replace(psi=np.array([2.0, -2.0, 3.0, 1.0]), y=np.full(B, 3.0)),
    )
    a, _ = run(base, p, TrackingError())
    b, _ = run(dataclasses.replace(base, trig="polynomial"), p, TrackingError())
    differ = 0
    for name, va in a.items():
        va, vb = np.asarray(va), np.asarray(b[name])
        if va.dtype.kind == "f":
            np.testing.assert_allclose(vb, va, rtol=1e-12, atol=1e-300, err_msg=name)
            differ += int(np.any(va != vb))
        else:
            np.testing.assert_array_equal(vb, va, err_msg=name)
    assert differ > 0


def test_trig_is_a_validated_config_key():
    from usvjax import config as cfg

    r = cfg.resolve({"simulation": {"trig": "polynomial", "duration": 1.0}})
    assert cfg.build_structure(r.values).trig == "polynomial"
    assert cfg.build_structure(cfg.resolve({}).values).trig == "libm"  # the default: today's program
    with pytest.raises(cfg.ConfigError, match="simulation.trig"):
        cfg.resolve({"simulation": {"trig": "fast"}})
