"""The fused engine (``usvjax.fused``, ``simulation.engine = "fused"``) against the XLA engine (run by
``tests/test_fused.py`` in a child process, see there).

The reference is independent of the code under test: the XLA engine's own run of the same
structure and params (``usvjax.batch.run``, a jitted ``lax.scan``), the program the fused engine
is translated from. The fused kernel is generated from the jaxpr and executed by Numba: its
statistics must equal XLA's to 1e-12 relative (the two differ at most in the last bits of libm
against XLA's transcendental functions), its numbers must not depend on the block size, the
thread count or a trajectory's place in the batch (bit for bit), and what it cannot translate
must run on XLA after one line naming it.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

pytest.importorskip("numba")

from conftest import UNI60, batch, run  # noqa: E402

import usvjax  # noqa: E402
from usvjax import config as cfg  # noqa: E402
from usvjax import fused  # noqa: E402
from usvjax.fused import _translate  # noqa: E402
from usvjax.metrics import Statistics  # noqa: E402

REL = 1e-12


def _rel_diff(a: dict, b: dict) -> dict:
    """max relative difference of each column (NaN == NaN; equal values: 0)."""
    out = {}
    for c in a:
        x, y = np.asarray(a[c], float), np.asarray(b[c], float)
        same = (x == y) | (np.isnan(x) & np.isnan(y))
        d = np.abs(x - y) / np.maximum(np.abs(x), 1e-300)
        out[c] = float(np.max(np.where(same, 0.0, d))) if x.size else 0.0
    return out


@pytest.fixture(scope="module")
def fused8(rows8):
    return fused.run_fused(UNI60, batch(rows8), Statistics(), fused.Options(lanes=4))


def test_paper_statistics_equal_xla(fused8, stats8):
    """The paper's closed loop (uniform disturbance, 60 s, eight varied rows): every Statistics
    column of the fused kernel equals the XLA engine's to 1e-12 relative."""
    assert set(fused8) == set(stats8)
    diff = _rel_diff(stats8, fused8)
    worst = max(diff, key=diff.get)
    assert diff[worst] <= REL, (worst, diff[worst])
    assert not fused8["diverged"].any() and fused8["e_rms"].min() > 0  # a real run, not an empty one


def test_invariant_to_blocks_threads_and_order(fused8, rows8):
    """Bit for bit: another block size, one thread instead of all, and the rows in another order
    at other places of a larger batch."""
    p = batch(rows8)
    one = fused.run_fused(UNI60, p, Statistics(), fused.Options(lanes=3, threads=1))
    order = [5, 2, 7, 0, 1, 3, 6, 4]
    shuffled = batch([rows8[i] for i in order] + [rows8[0]] * 3)
    other = fused.run_fused(UNI60, shuffled, Statistics(), fused.Options(lanes=8, threads=2))
    for c in fused8:
        np.testing.assert_array_equal(one[c], fused8[c], err_msg=c)
        np.testing.assert_array_equal(other[c][: len(order)], np.asarray(fused8[c])[order], err_msg=c)


def _xla_and_fused(over: list[str], capsys) -> tuple[dict, dict]:
    """The paper config with ``over``: statistics of its first 4 trajectories through
    ``usvjax.batch.run`` on the XLA engine and with ``simulation.engine = "fused"`` (the config key,
    which changes nothing else of the structure); the fused run prints no fallback line."""
    v = cfg.load(cfg.example_path("paper"), over).values
    xla = cfg.build_structure(v)
    assert xla.engine == "xla"
    v_fused = cfg.load(cfg.example_path("paper"), [*over, 'simulation.engine="fused"']).values
    structure = cfg.build_structure(v_fused)
    assert structure.engine == "fused" and dataclasses.replace(structure, engine="xla") == xla
    params = cfg.build_params(v, usvjax.trajectory_keys(v["simulation.seed"], np.arange(4)))
    ref, _ = usvjax.batch.run(xla, params, Statistics())
    capsys.readouterr()
    got, _ = usvjax.batch.run(structure, params, Statistics())
    assert capsys.readouterr().err == ""  # no fallback to XLA
    return ref, got


def test_baseline_controller_other_vessel_gaussian_disturbance(capsys, monkeypatch):
    """Another program: the backstepping baseline (its derivatives by ``jax.jvp``) on CyberShip II
    with a Gaussian disturbance, through ``usvjax.batch.run`` with ``simulation.engine = "fused"``
    (the config key): it runs on the fused engine (no fallback line) and agrees."""
    monkeypatch.delenv("USVJAX_FUSED_QUIET", raising=False)
    over = [
        'controller.kind="backstepping"',
        'plant.kind="cybership2"',
        'disturbance.kind="gaussian"',
        "simulation.duration=20.0",
    ]
    ref, got = _xla_and_fused(over, capsys)
    diff = _rel_diff(ref, got)
    worst = max(diff, key=diff.get)
    assert diff[worst] <= REL, (worst, diff[worst])
    assert np.isfinite(got["e_rms"]).all()


@pytest.mark.slow  # a kernel of the sea: ~2 min to compile on 2 cores
def test_sea_runs_fused_and_agrees(capsys, monkeypatch):
    """The sea (a constant current, a steady wind with Blendermann's coefficients of a traced
    vessel type, JONSWAP waves of a traced WMO sea-state code: table rows taken by selects, no
    gather; Box-Muller normals through the polynomial log) runs on the fused engine, no fallback
    line, and agrees with the XLA engine: the polynomials' last bits, carried 20 s."""
    monkeypatch.delenv("USVJAX_FUSED_QUIET", raising=False)
    over = [
        'current.kind="constant"',
        "current.speed=0.3",
        "current.direction=90.0",
        'wind.kind="constant"',
        "wind.speed=8.0",
        "wind.direction=45.0",
        'waves.kind="jonswap"',
        "waves.sea_state=2",
        "simulation.duration=20.0",
    ]
    ref, got = _xla_and_fused(over, capsys)
    # rows off the +-pi heading wrap of eq. (3) (where the law jumps, a last bit can choose another
    # branch; the 8 m/s wind on the 3 m craft takes one of the four there): ``fused_agreement.py``'s classes
    off_wrap = (np.asarray(ref["psi_e_max"]) < 3.0) & (np.asarray(got["psi_e_max"]) < 3.0)
    assert off_wrap.sum() >= 3
    diff = _rel_diff(
        {c: np.asarray(a)[off_wrap] for c, a in ref.items()}, {c: np.asarray(a)[off_wrap] for c, a in got.items()}
    )
    worst = max(diff, key=diff.get)
    assert diff[worst] <= 1e-9, (worst, diff[worst])


def test_engine_key_hidden_at_default():
    """``simulation.engine`` at its default is not in the canonical config (hashes unchanged)."""
    r = cfg.load(cfg.example_path("paper"), [])
    assert "engine" not in r.to_dict().get("simulation", {})
    r2 = cfg.load(cfg.example_path("paper"), ['simulation.engine="fused"'])
    assert r2.to_dict()["simulation"]["engine"] == "fused"


def test_unsupported_primitive_is_named():
    """A primitive without a rule raises ``Unsupported`` naming it (erf_inv here)."""
    jx = jax.make_jaxpr(lambda x: jax.lax.erf_inv(x) + 1.0)(jnp.float64(0.5))
    with pytest.raises(_translate.Unsupported, match="erf_inv"):
        _translate.Emitter().closed(jx, [_translate.Val(["x"], (), np.dtype(np.float64), False)])


def test_typed_key_is_unsupported_not_an_error():
    """A typed PRNG key (dtype key<fry>, not a NumPy dtype) inside the program is reported as
    ``Unsupported`` (so the run falls back to XLA), not raised as a TypeError."""
    jx = jax.make_jaxpr(lambda x: jax.random.uniform(jax.random.key(0), ()) + x)(jnp.float64(0.5))
    with pytest.raises(_translate.Unsupported, match="dtype key"):
        _translate.Emitter().closed(jx, [_translate.Val(["x"], (), np.dtype(np.float64), False)])


def test_fallback_runs_xla_after_one_line(monkeypatch, capsys, rows8, stats8):
    """A batch run whose program holds an untranslatable primitive (atan2's rule removed here)
    runs on XLA, after one line naming the primitive: the XLA engine's numbers exactly."""
    monkeypatch.setattr(_translate.Emitter, "p_atan2", None)  # no rule for atan2
    monkeypatch.delenv("USVJAX_FUSED_QUIET", raising=False)
    fused._run._program.cache_clear()
    try:
        got, _ = run(dataclasses.replace(UNI60, engine="fused"), batch(rows8))
    finally:
        fused._run._program.cache_clear()
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "atan2" in err[0] and "xla" in err[0], err
    for c in stats8:
        np.testing.assert_array_equal(got[c], stats8[c], err_msg=c)


def test_fast_trig_polynomials_within_one_ulp():
    """``fast_trig``'s sin/cos (fdlibm kernels) and atan2 (fdlibm s_atan.c / e_atan2.c) against
    NumPy's (the C library's) to 1 ulp, with the signed zeros and quadrants of atan2."""
    from usvjax.fused import _trig

    rng = np.random.default_rng(3)
    x = rng.uniform(-50.0, 50.0, 2000)
    s, c = np.array([_trig.sincos(v) for v in x]).T
    for got, want in ((s, np.sin(x)), (c, np.cos(x))):
        assert np.max(np.abs(got - want) / np.spacing(np.abs(want))) <= 1.0
    y, z = rng.normal(size=2000) * 10.0 ** rng.integers(-6, 6, 2000), rng.normal(size=2000)
    a = np.array([_trig.atan2(u, w) for u, w in zip(y, z, strict=True)])
    assert np.max(np.abs(a - np.arctan2(y, z)) / np.spacing(np.abs(np.arctan2(y, z)))) <= 1.0
    for u, w in [(0.0, 1.0), (-0.0, 1.0), (0.0, -1.0), (-0.0, -1.0), (2.0, 0.0), (-2.0, -0.0)]:
        with np.errstate(divide="ignore"):  # |y| / 0 = inf, as in the kernel (error_model="numpy")
            got = _trig.atan2(np.float64(u), np.float64(w))
        want = np.arctan2(u, w)
        assert got == want and np.signbit(got) == np.signbit(want), (u, w, got, want)


def test_fast_log_within_one_ulp():
    """``fast_trig``'s log (fdlibm e_log.c's reduction and polynomial, one form for every f)
    against the C library's ``math.log`` to 1 ulp: uniforms on (0, 1) as the sea's Box-Muller
    draws them, numbers across the whole exponent range, subnormals, values near 1 (where
    e_log.c takes its shorter forms) and near sqrt(2); 0, -0, negatives, inf and NaN exactly."""
    import math

    import numba

    from usvjax.fused._log import log

    @numba.njit(error_model="numpy")
    def many(x):
        out = np.empty_like(x)
        for i in range(x.size):
            out[i] = log(x[i])
        return out

    rng = np.random.default_rng(5)
    x = np.concatenate(
        [
            (rng.integers(0, 2**32, 20000) + 0.5) * 2.0**-32,
            np.exp(rng.uniform(-708.0, 709.0, 20000)),
            1.0 + rng.uniform(-(2.0**-20), 2.0**-20, 5000),
            1.0 + rng.uniform(-0.01, 0.01, 5000),
            math.sqrt(2.0) * (1.0 + rng.uniform(-1e-6, 1e-6, 2000)),
            np.array([5e-324, 1e-310, 2.2250738585072014e-308, 0.5, 1.0, 2.0, 1.7976931348623157e308]),
        ]
    )
    got = many(x)
    want = np.array([math.log(v) for v in x])
    err = np.abs(got - want) / np.spacing(np.abs(np.where(want == 0.0, 1.0, want)))
    assert np.max(err) <= 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        special = many(np.array([0.0, -0.0, -1.0, -np.inf, np.inf, np.nan]))
    assert list(special[:2]) == [-np.inf, -np.inf] and special[4] == np.inf
    assert np.isnan(special[[2, 3, 5]]).all()


def test_user_controller_runs_fused_unchanged(tmp_path, monkeypatch, capsys):
    """The docs' user controller (docs/extending/controller.md, the block exactly as printed)
    chosen by ``controller.kind`` runs on the fused engine with no code of its own: no fallback
    line, and its statistics agree with the XLA engine's."""
    import sys

    from _docs import user_controller_code

    (tmp_path / "fused_user_controller.py").write_text(user_controller_code())
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delenv("USVJAX_FUSED_QUIET", raising=False)
    over = ['controller.kind="fused_user_controller:SpeedHeading"', "simulation.duration=30.0"]
    try:
        v = cfg.load(cfg.example_path("paper"), over).values
        xla = cfg.build_structure(v)
        params = cfg.build_params(v, usvjax.trajectory_keys(v["simulation.seed"], np.arange(4)))
        ref, _ = usvjax.batch.run(xla, params, Statistics())
        capsys.readouterr()
        got, _ = usvjax.batch.run(dataclasses.replace(xla, engine="fused"), params, Statistics())
        assert capsys.readouterr().err == ""  # ran on the fused engine
    finally:
        sys.modules.pop("fused_user_controller", None)
    diff = _rel_diff(ref, got)
    worst = max(diff, key=diff.get)
    assert diff[worst] <= REL, (worst, diff[worst])
    assert np.isfinite(got["e_rms"]).all() and got["e_rms"].min() > 0


def test_shared_params_read_once_same_numbers(fused8, rows8):
    """Leaves equal in every row of a batch (``usvjax.simulate.shared_leaves``) are read once per
    block and what depends on them alone is computed once per step: row 0 alone (three copies of
    it, every leaf but the key shared) gives the numbers it gives among the eight varied rows,
    bit for bit."""
    from usvjax.simulate import shared_leaves

    copies = batch([rows8[0]] * 3)
    flags = shared_leaves(copies)
    leaves = jax.tree.leaves(copies)
    assert flags is not None and sum(flags) == len(leaves) - 1  # all but the key
    assert shared_leaves(batch(rows8)) != flags  # the varied batch reads some leaves per lane
    got = fused.run_fused(UNI60, copies, Statistics(), fused.Options(lanes=4))
    for c in fused8:
        np.testing.assert_array_equal(got[c][0], np.asarray(fused8[c])[0], err_msg=c)


def test_shared_leaves_compares_bytes():
    """A leaf is shared only if every row has its first row's bytes: -0.0 is not 0.0; the key
    and a batch of one are never shared."""
    from usvjax.simulate import Params, shared_leaves

    keys = np.asarray(usvjax.trajectory_keys(0, np.arange(2)))
    p = batch([Params(key=keys[0]), Params(key=keys[1])])
    names = [jax.tree_util.keystr(k) for k, _ in jax.tree_util.tree_flatten_with_path(p)[0]]
    flags = shared_leaves(p)
    assert flags is not None and not flags[names.index(".key")] and flags[names.index(".divergence_bound")]
    signed = p._replace(divergence_bound=np.array([0.0, -0.0]))
    assert not shared_leaves(signed)[names.index(".divergence_bound")]
    assert shared_leaves(batch([Params(key=keys[0])])) is None
