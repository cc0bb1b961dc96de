"""Conformance of every registered forcing kind: the disturbance kinds (``DISTURBANCES``) and the
sea's components (``SEA_COMPONENTS``). A kind joins these tests by being registered.

What every kind must satisfy (the engine relies on it): the numbers of step k depend only on the
trajectory's key and k (not on which steps are drawn together, nor on the batch: ``vmap`` over
keys gives each key's own numbers), a kind that declares no noise does not read it, values are
finite with the documented shapes, the memory keeps its structure over a step (``lax.scan``).
Kinds with a known law are checked against it: moments of ``uniform`` / ``gaussian`` with
tolerances from the central limit theorem, the ``gauss_markov`` stationary variance and
autocorrelation exp(-lag dt / T), exact values of ``none``, ``bias``, ``step``, ``sine``, ``table``.
"""

from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import usvjax  # noqa: F401  (float64, as the command line)
from usvjax.fields import choices_of
from usvjax.model import (
    DISTURBANCES,
    SEA_COMPONENTS,
    CurrentParams,
    DisturbanceParams,
    DisturbanceSpec,
    PlantState,
    Sea,
    SeaParams,
    WaveParams,
    WindParams,
)
from usvjax.model import disturbance as D
from usvjax.simulate import trajectory_key

KEY, KEY2 = trajectory_key(7, 1), trajectory_key(7, 2)
DT = 0.01
N_STEPS = 600  # the run length table rows are spread over
TABLE = ((1.0, -2.0, 3.0), (0.5, 0.25, -4.0), (7.0, 0.0, 1.0))
AMP = np.array([4.0, 2.0, 8.0])  # A axis_i of ``_params``
N_SHORT = 50  # steps of the short series (one compiled scan per kind)


def _params(kind: str, **kw) -> DisturbanceParams:
    base = DisturbanceParams(
        amplitude=4.0, axis1=1.0, axis2=0.5, axis3=2.0, correlation_time=0.05, step_time=0.3, period=0.7
    )
    p = DisturbanceParams(*map(jnp.asarray, base._replace(table=(), **kw)))
    return p._replace(table=jnp.asarray(TABLE) if DISTURBANCES[kind].needs_table else ())


SPECS = [DisturbanceSpec(kind=k) for k in DISTURBANCES] + [DisturbanceSpec(kind="uniform", range="positive")]
IDS = [f"{s.kind}-{s.range}" if s.kind == "uniform" else s.kind for s in SPECS]


@functools.partial(jax.jit, static_argnames=("spec", "n"))
def _series(spec, params, key, n):
    """tau_w (n, 3) of steps 0..n-1 of one trajectory, drawn in one block and applied in a scan."""
    noise = D.draw_block(spec, params, key, jnp.arange(n, dtype=jnp.int32), DT, jnp.float64, N_STEPS)

    def body(st, kn):
        k, nk = kn
        w, st = D.sample(spec, params, st, nk, k * DT, DT, jnp.float64)
        return st, w

    _, ws = jax.lax.scan(body, D.init(spec, params, key, jnp.float64), (jnp.arange(n), noise))
    return ws


# --- every disturbance kind -----------------------------------------------------------------------


@functools.partial(jax.jit, static_argnames=("spec",))
def _conformance(spec, p):
    """One program per kind: steps 0..39 drawn in one block, in three blocks, picked in any
    order, under vmap over keys, and under another key; one step from the memory at t = 0 and
    N_SHORT steps under scan."""

    def block(key, ks):
        return D.draw_block(spec, p, key, ks, DT, jnp.float64, N_STEPS)

    ks = jnp.arange(40, dtype=jnp.int32)
    full = block(KEY, ks)
    parts = jnp.concatenate([block(KEY, ks[a:b]) for a, b in ((0, 1), (1, 13), (13, 40))])
    picked = block(KEY, jnp.asarray([31, 2, 17, 2], jnp.int32))
    batch3 = jax.vmap(block, in_axes=(0, None))(jnp.stack([KEY2, KEY, KEY2]), ks)
    batch1 = jax.vmap(block, in_axes=(0, None))(jnp.stack([KEY]), ks)
    # one step from the memory at t = 0, and the first N_SHORT steps under scan
    s0 = D.init(spec, p, KEY, jnp.float64)
    w, s1 = D.sample(spec, p, s0, full[0], 0.0, DT, jnp.float64)
    return (full, parts, picked, batch3, batch1, block(KEY2, ks)), (s0, w, s1, _series(spec, p, KEY, N_SHORT))


@pytest.mark.parametrize("spec", SPECS, ids=IDS)
def test_draw_depends_only_on_key_and_step(spec):
    full, parts, picked, batch3, batch1, other = map(np.asarray, _conformance(spec, _params(spec.kind, hold=0.0))[0])
    assert full.shape == (40, 3) and full.dtype == np.float64 and np.all(np.isfinite(full))
    np.testing.assert_array_equal(parts, full)  # chunk invariance
    np.testing.assert_array_equal(picked, full[[31, 2, 17, 2]])  # any order, repeats: row k is step k's
    np.testing.assert_array_equal(batch3[1], batch1[0])  # batch invariance: each key's own draw
    np.testing.assert_allclose(batch3[0], other, rtol=1e-15, atol=0)  # vmapped vs not: equal up to fusion
    # a kind that declares no noise does not read the key's random numbers; one that does, does
    assert np.array_equal(other, full) != D.uses_noise(spec)


@pytest.mark.parametrize("spec", SPECS, ids=IDS)
def test_sample_is_finite_and_keeps_its_memory_structure(spec):
    s0, w, s1, ws = _conformance(spec, _params(spec.kind))[1]
    assert w.shape == (3,) and w.dtype == jnp.float64 and np.all(np.isfinite(w))
    assert jax.tree.structure(s1) == jax.tree.structure(s0)
    for a, b in zip(jax.tree.leaves(s0), jax.tree.leaves(s1), strict=True):
        assert a.shape == b.shape and a.dtype == b.dtype and np.all(np.isfinite(b))
    ws = np.asarray(ws)  # under scan: the memory's structure is kept
    assert ws.shape == (N_SHORT, 3) and np.all(np.isfinite(ws))
    np.testing.assert_array_equal(ws[0], w)  # the scan's first step is the single step from init


@pytest.mark.parametrize(
    "spec", [s for s in SPECS if D.uses_noise(s)], ids=[i for s, i in zip(SPECS, IDS) if D.uses_noise(s)]
)
def test_random_sample_is_held_over_hold(spec):
    p = _params(spec.kind, hold=0.05)  # a new sample every 5 steps of 0.01 s
    d = np.asarray(_conformance(spec, p)[0][0])
    blocks = d.reshape(8, 5, 3)
    assert np.all(blocks == blocks[:, :1])
    assert np.all(np.diff(blocks[:, 0], axis=0) != 0.0)


# --- laws of the built-in kinds -------------------------------------------------------------------

N_LAW = 20000  # samples per axis for the moment checks
Z = 5.0  # tolerance in standard errors (a false alarm has probability ~6e-7 per check)


def _within(estimate, expected, se, what):
    assert np.all(np.abs(np.asarray(estimate) - expected) <= Z * np.asarray(se)), (what, estimate, expected, se)


def test_uniform_moments_within_clt_bounds():
    for rng, mean, var, var4 in (("symmetric", 0.0, 1 / 3, 1 / 5), ("positive", 0.5, 1 / 12, 1 / 80)):
        ws = np.asarray(_series(DisturbanceSpec("uniform", rng), _params("uniform"), KEY, N_LAW)) / AMP
        lo = -1.0 if rng == "symmetric" else 0.0
        assert np.all((ws > lo) & (ws < 1.0))
        # U on (lo, 1): the mean's standard error sqrt(var / n); the variance's sqrt((mu4 - var^2) / n)
        _within(ws.mean(axis=0), mean, math.sqrt(var / N_LAW), f"{rng} mean")
        _within(ws.var(axis=0), var, math.sqrt((var4 - var**2) / N_LAW), f"{rng} variance")


def test_gaussian_moments_within_clt_bounds():
    ws = np.asarray(_series(DisturbanceSpec("gaussian"), _params("gaussian"), KEY, N_LAW)) / AMP
    _within(ws.mean(axis=0), 0.0, math.sqrt(1 / N_LAW), "mean")
    _within(ws.var(axis=0), 1.0, math.sqrt(2 / N_LAW), "variance")  # mu4 - sigma^4 = 2 for N(0, 1)
    _within(np.corrcoef(ws.T)[np.triu_indices(3, 1)], 0.0, math.sqrt(1 / N_LAW), "axes independent")


def test_gauss_markov_stationary_variance_and_autocorrelation():
    tc = 0.05
    phi = math.exp(-DT / tc)
    ws = (
        np.asarray(_series(DisturbanceSpec("gauss_markov"), _params("gauss_markov", correlation_time=tc), KEY, N_LAW))
        / AMP
    )
    # AR(1) with coefficient phi, stationary from step 0: variance 1; the sample variance's standard
    # error is sqrt(2 (1 + phi^2) / ((1 - phi^2) n)) (Bartlett), the lag-L autocorrelation's is
    # sqrt(((1 + phi^2)(1 - phi^2L) / (1 - phi^2) - 2 L phi^2L) / n)
    _within(ws.var(axis=0), 1.0, math.sqrt(2 * (1 + phi**2) / ((1 - phi**2) * N_LAW)), "variance")
    for lag in (1, 5):
        r = [np.corrcoef(ws[:-lag, i], ws[lag:, i])[0, 1] for i in range(3)]
        rho2 = phi ** (2 * lag)
        se = math.sqrt(((1 + phi**2) * (1 - rho2) / (1 - phi**2) - 2 * lag * rho2) / N_LAW)
        _within(r, math.exp(-lag * DT / tc), se, f"autocorrelation at lag {lag}")
    # exactly stationary at t = 0: w_0 = A_i n, n ~ N(0, 1) over trajectories
    keys = jnp.stack([trajectory_key(9, i) for i in range(2000)])
    p = _params("gauss_markov")
    w0 = np.asarray(jax.vmap(lambda k: D.init(DisturbanceSpec("gauss_markov"), p, k, jnp.float64).w)(keys)) / AMP
    _within(w0.var(axis=0), 1.0, math.sqrt(2 / 2000), "variance at t = 0")


def test_deterministic_kinds_exact():
    n = N_SHORT  # step_time 0.3 s = step 30; the sine's period 0.7 s = 70 steps, phase checked pointwise
    t = np.arange(n) * DT
    assert np.all(np.asarray(_series(DisturbanceSpec("none"), _params("none"), KEY, n)) == 0.0)
    np.testing.assert_array_equal(
        _series(DisturbanceSpec("bias"), _params("bias"), KEY, n), np.broadcast_to(AMP, (n, 3))
    )
    step = np.asarray(_series(DisturbanceSpec("step"), _params("step"), KEY, n))
    np.testing.assert_array_equal(step, np.where((t >= 0.3)[:, None], AMP, 0.0))  # on from step_time (step 30)
    p = _params("sine")
    phase = np.asarray(D.init(DisturbanceSpec("sine"), p, KEY, jnp.float64).phase)
    assert np.all((phase >= 0) & (phase < 2 * np.pi)) and len(set(phase)) == 3
    sine = np.asarray(_series(DisturbanceSpec("sine"), p, KEY, n))
    np.testing.assert_allclose(sine, AMP * np.sin(2 * np.pi * t[:, None] / 0.7 + phase), rtol=0, atol=1e-12)
    # table: row floor(k S / N) during step k, the last row also at k = N
    ks = np.array([0, 199, 200, 399, 400, 599, 600])
    rows = np.asarray(
        D.draw_block(
            DisturbanceSpec("table"), _params("table"), KEY, jnp.asarray(ks, jnp.int32), DT, jnp.float64, N_STEPS
        )
    )
    np.testing.assert_array_equal(rows, np.asarray(TABLE)[[0, 0, 1, 1, 2, 2, 2]])


def test_every_builtin_kind_has_a_law_above():
    """A built-in kind gets a closed-form check in this file (a test-only kind need not)."""
    checked = {"none", "uniform", "gaussian", "gauss_markov", "bias", "step", "sine", "table"}
    assert set(D.KINDS) == checked


# --- every sea component --------------------------------------------------------------------------

SEA = [(sec, kind) for sec, reg in SEA_COMPONENTS.items() for kind in reg]
SEA_P = SeaParams(
    CurrentParams(speed=0.3, direction=20.0, speed_time=3.0, direction_time=5.0),
    WindParams(speed=6.0, direction=100.0),
    WaveParams(hs=0.8, tp=4.0, direction=45.0),
)
PLANT = PlantState(*(jnp.asarray(v, jnp.float64) for v in (1.0, 2.0, 0.3, 1.1, -0.2, 0.05)))
DT_SEA = 0.05


def _run_sea(sea: Sea, key, n: int):
    """The held values of ``n`` steps of one trajectory."""
    st = sea.init(SEA_P, key, jnp.float64)
    out = []
    for k in range(n):
        held, st = sea.step(SEA_P, st, key, k, k * DT_SEA, DT_SEA)
        out.append(held)
    return out


N1, N2 = (0.3, -1.2), (2.0, 0.7)  # two pairs of standard normals


@functools.partial(jax.jit, static_argnames=("section", "kind"))
def _sea_conformance(section, kind):
    """One program per kind. The kind alone: its memory at t = 0, one step from it with the
    normals N1 and with N2, its force after the first. In a ``Sea``: two steps with every other
    section off and with the other sections' last kinds on; the first step of key KEY in a batch
    of three keys and of one."""
    comp = SEA_COMPONENTS[section][kind]()
    p = getattr(SEA_P, section)
    n, n2 = tuple(map(jnp.asarray, N1)), tuple(map(jnp.asarray, N2))
    s0 = comp.init(p, n, KEY, DT_SEA, jnp.float64)
    held, s1 = comp.step(p, s0, n, DT_SEA)
    f = comp.forces(p, held, PLANT, jnp.cos(PLANT.psi), jnp.sin(PLANT.psi))
    alone = (s0, (held, s1), f, comp.step(p, s0, n2, DT_SEA))
    others = {s: list(reg) for s, reg in SEA_COMPONENTS.items() if s != section}
    runs = []
    for combo in ([r[0] for r in others.values()], [r[-1] for r in others.values()]):  # all none / the last kinds
        runs.append(_run_sea(Sea(**dict(zip(others, combo)), **{section: kind}, dt=DT_SEA), KEY, 2))
    sea = Sea(**{section: kind}, dt=DT_SEA)

    def first_step(keys):
        st = jax.vmap(lambda k: sea.init(SEA_P, k, jnp.float64))(keys)
        return jax.vmap(lambda s, k: sea.step(SEA_P, s, k, 0, 0.0, DT_SEA))(st, keys)[0]

    return alone, (runs, first_step(jnp.stack([KEY2, KEY, KEY2])), first_step(jnp.stack([KEY])))


@pytest.mark.parametrize(("section", "kind"), SEA, ids=[f"{s}-{k}" for s, k in SEA])
def test_sea_component_conformance(section, kind):
    comp = SEA_COMPONENTS[section][kind]
    s0, (held, s1), f, (held2, s2) = _sea_conformance(section, kind)[0]
    assert jax.tree.structure(s1) == jax.tree.structure(s0)
    for a, b in zip(jax.tree.leaves(s0), jax.tree.leaves(s1), strict=True):
        assert a.shape == b.shape and a.dtype == b.dtype
    assert all(np.all(np.isfinite(x)) for x in jax.tree.leaves((s0, s1, held)))
    assert (f is None) == (held is None or section == "current")  # the current acts through nu_r, not as a force
    if f is not None:
        assert len(f) == 3 and all(np.isfinite(float(x)) for x in f)
    # a kind that declares no noise does not read it; one that declares it, does
    same = all(np.array_equal(a, b) for a, b in zip(jax.tree.leaves((held, s1)), jax.tree.leaves((held2, s2))))
    assert same != comp.uses_noise
    assert comp.active == (kind != "none")


@pytest.mark.parametrize(("section", "kind"), SEA, ids=[f"{s}-{k}" for s, k in SEA])
def test_sea_component_numbers_depend_only_on_key_and_step(section, kind):
    """The section's values do not depend on the other sections' kinds (each reads its own
    counter-based numbers), nor on the batch (vmap over keys)."""
    (alone, among), batch3, batch1 = _sea_conformance(section, kind)[1]
    index = ("current", "wind", "waves").index(section)
    for h_a, h_b in zip(alone, among, strict=True):
        a, b = h_a[index], h_b[index]
        assert (a is None) == (b is None)
        if a is not None:  # a section's held values: an array or a NamedTuple of them (with its fixed numbers)
            assert jax.tree.structure(a) == jax.tree.structure(b)
            for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True):
                np.testing.assert_array_equal(x, y)
    for a, b in zip(jax.tree.leaves(batch3), jax.tree.leaves(batch1), strict=True):
        np.testing.assert_array_equal(a[1], b[0])  # key KEY's first step in a batch of 3 and of 1


def test_sea_choices_come_from_the_registries():
    from usvjax.model import CurrentSpec, WaveSpec, WindSpec, current, waves, wind

    for spec, kinds, section in (
        (CurrentSpec, current.KINDS, "current"),
        (WindSpec, wind.KINDS, "wind"),
        (WaveSpec, waves.KINDS, "waves"),
    ):
        assert kinds == tuple(SEA_COMPONENTS[section])
        assert choices_of(spec)["kind"] == kinds
    assert choices_of(DisturbanceSpec)["kind"] == D.KINDS == tuple(DISTURBANCES)
    table = D.kinds_table()  # the docs' table of kinds: one row per registered kind, its docstring's first line
    assert [line.split("`")[1] for line in table.splitlines()[2:]] == list(DISTURBANCES)
    assert DISTURBANCES["sine"].summary() in table
    with pytest.raises(ValueError, match="unknown wind kind 'hurricane'"):
        Sea(wind="hurricane")
