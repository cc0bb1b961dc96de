"""Batching: a row's result does not depend on its batch; new numbers never recompile.

Observed (x86-64, XLA CPU, float64): rows are bit-for-bit the same in batches of any size
>= 2 and at any position. ``usvjax.simulate.simulate`` itself, called with a batch of ONE, is
not: XLA drops the size-1 batch dimension and compiles different (scalar) code, so a B = 1 row
differs in the last bits already at t = 0 (V_initial ~1e-15 relative) and statistics that
accumulate differences differ by up to ~1e-13 (tau_u_tv, V_max_increase). ``metrics.run`` pads
a batch to at least two rows, so at that level B = 1 is bit-for-bit equal too.

On an earlier engine revision (before the fusion barriers) the last row of a batch of size
1 (mod 4) (B = 5, 9, 13) also differed in the last bits (XLA's scalar remainder loop after
4-wide vectors); if ``test_batch_of_5_equals_batch_of_8_bit_for_bit`` ever fails in position 4
only, by ~1e-15, that is this effect.
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import IDX3, IDX5, UNI60, ZOH_SOLVED, batch, row, run

import usvjax  # noqa: F401
from usvjax.controller import PaperGains
from usvjax.metrics import COLUMNS, Statistics
from usvjax.model import DisturbanceParams, MassDampingScale
from usvjax.simulate import InitialOffset, RecordSpec, cast_params, simulate, trajectory_key


def _assert_rows_equal(got, want, idx, exact=True, cols=COLUMNS):
    for c in cols:
        a, b = np.asarray(got[c]), np.asarray(want[c])[list(idx)]
        if exact:
            np.testing.assert_array_equal(a, b, err_msg=c)
        else:
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-300, err_msg=c)


def test_rows_differ(stats8):
    """The eight rows are genuinely different trajectories (seeds, gains, masses, offsets)."""
    assert len(np.unique(stats8["e_rms"])) == 8
    assert len(np.unique(stats8["tau_u_tv"])) == 8


@pytest.mark.slow
def test_batch_of_3_equals_batch_of_8_bit_for_bit(stats8, stats3):
    _assert_rows_equal(stats3, stats8, IDX3)


def test_batch_of_8_permuted_bit_for_bit(stats8, rows8):
    perm = [3, 7, 0, 5, 1, 6, 2, 4]
    st, _ = run(UNI60, batch([rows8[i] for i in perm]))
    _assert_rows_equal(st, stats8, perm)


@pytest.mark.slow
def test_batch_of_5_equals_batch_of_8_bit_for_bit(stats8, rows8):
    st, _ = run(UNI60, batch([rows8[i] for i in IDX5]))
    _assert_rows_equal(st, stats8, IDX5)


@pytest.mark.slow
def test_run_with_one_row_equals_batch_of_8_bit_for_bit(stats8, rows8):
    """``metrics.run`` pads B = 1 to two rows, so one trajectory alone is bit-for-bit the same."""
    for i in (3, 6):
        st, _ = run(UNI60, batch([rows8[i]]))
        _assert_rows_equal(st, stats8, [i])


@pytest.mark.slow
def test_simulate_with_batch_of_1_equals_batch_of_8_to_1e12(stats8, rows8):
    """The raw jitted ``simulate`` with B = 1 compiles a different program (see the module
    docstring): equal to rtol 1e-12, not bit for bit."""
    res, _ = simulate(UNI60, cast_params(batch([rows8[6]]), jnp.float64), Statistics(), None)
    _assert_rows_equal({c: np.asarray(res[c]) for c in COLUMNS}, stats8, [6], exact=False)


def test_new_numbers_do_not_recompile(stats8, rows8):
    """Gains, masses, amplitudes, initial offsets and seeds are traced: same shapes, same
    executable. A structural change (timing) compiles a new one."""
    run(UNI60, batch(rows8))  # warm (already compiled by stats8)
    compiles = []  # XLA compilations from here on (jax.monitoring reports each one)

    def count(name, secs, **kw):
        if name == "/jax/core/compile/backend_compile_duration":
            compiles.append(name)

    jax.monitoring.register_event_duration_secs_listener(count)
    new = [
        r._replace(
            key=np.asarray(trajectory_key(99, i)),
            gains=PaperGains(k1=0.1, k2=0.45, k3=25.0 + i, k4=0.7, k5=9.0, gamma1=0.5),
            scale=MassDampingScale(m11=0.9, m22=1.1, m33=1.05, d11=1.2),
            disturbance=DisturbanceParams(amplitude=1.0 + i),
            initial=InitialOffset(x=0.5, y=-0.2 * (i % 3), psi=-0.03, u=-0.1, v=0.01, r=0.001),
            divergence_bound=500.0,
        )
        for i, r in enumerate(rows8)
    ]
    st, _ = run(UNI60, batch(new))
    assert compiles == []
    assert not np.any(st["e_rms"] == stats8["e_rms"])  # the new numbers were used
    # timing = "zoh" (and the literal r_dot) at a duration no other test compiles: a new program in this
    # process whatever ran before it (the suite runs files in any order, on several workers)
    structural = dataclasses.replace(ZOH_SOLVED, duration=19.0)
    run(structural, batch(new[:3]))
    n1 = len(compiles)
    assert n1 >= 1  # the zoh variant compiled ...
    run(structural, batch(rows8[:3]))  # ... and is now reused in turn
    assert len(compiles) == n1


@pytest.mark.parametrize("seed_change", ["seed", "index"])
def test_trajectory_key_depends_on_seed_and_index_only(seed_change):
    a = np.asarray(trajectory_key(11, 3))
    b = np.asarray(trajectory_key(12, 3) if seed_change == "seed" else trajectory_key(11, 4))
    assert a.dtype == np.uint32 and a.shape == (2,)
    assert not np.array_equal(a, b)
    np.testing.assert_array_equal(a, np.asarray(row(3).key))


@pytest.mark.slow
def test_sub_batches_equal_one_call_bit_for_bit(stats8, rows8):
    """A batch run as consecutive sub-batches (the last one padded) gives every row, statistics
    and records, bit for bit as one call does."""
    rec = RecordSpec(channels=("e", "tau_r"), every=500)
    one, rec_one = usvjax.batch.run(UNI60, batch(rows8), Statistics(), rec, sub_batch=None)
    _assert_rows_equal(one, stats8, range(8))
    st, rec_sub = usvjax.batch.run(UNI60, batch(rows8[:7]), Statistics(), rec, sub_batch=2)
    assert -(-7 // (2 * len(usvjax.batch.devices_for(7)))) >= 2  # it did split
    _assert_rows_equal(st, stats8, range(7))
    for c in rec.channels:
        np.testing.assert_array_equal(rec_sub[c], rec_one[c][:7], err_msg=c)


def test_sub_batches_are_equal_and_in_order(monkeypatch):
    """The split: equal sub-batches of at most ``sub_batch`` rows per device, a multiple of the
    device count, the last one padded, the rows put back in order."""
    from usvjax.batch import _run

    calls = []

    def fake(structure, params, observer, record, devs, rows=0, shared=None):
        n = int(np.shape(params.key)[0])
        calls.append((n, rows, len(devs)))
        first = np.asarray(params.observer.band)  # each row's own number comes back as its statistic
        return {"e_final": first}, (None if record is None else {"e": first[:, None]})

    monkeypatch.setattr(_run, "_run_once", fake)
    devs = jax.local_devices()[:1] * 2  # two "devices" (only counted by the split)
    p = batch([row(0, observer=row(0).observer._replace(band=float(i))) for i in range(11)])
    obs = SimpleNamespace(columns=("e_final",))
    st, rec = usvjax.batch.run(UNI60, p, obs, RecordSpec(channels=("e",), every=1), devices=devs, sub_batch=2)
    assert calls == [(4, 4, 2), (4, 4, 2), (3, 4, 2)]  # 11 rows: 3 calls of 4 (one padding row)
    np.testing.assert_array_equal(st["e_final"], np.arange(11.0))
    np.testing.assert_array_equal(rec["e"][:, 0], np.arange(11.0))
    calls.clear()
    usvjax.batch.run(UNI60, p, obs, devices=devs, sub_batch=3)  # 11 rows, <= 6 per call: 2 calls of 6
    assert calls == [(6, 6, 2), (5, 6, 2)]
    calls.clear()
    usvjax.batch.run(UNI60, p, obs, devices=devs, sub_batch=None)
    assert calls == [(11, 0, 2)]
    calls.clear()
    monkeypatch.setitem(_run.SUB_BATCH, "cpu", 3)  # "auto" (the default): the platform's size
    usvjax.batch.run(UNI60, p, obs, devices=devs)
    assert calls == [(6, 6, 2), (5, 6, 2)]
    for bad in (1, 2.5, "big"):
        with pytest.raises(ValueError, match="sub_batch must be >= 2"):
            usvjax.batch.run(UNI60, p, obs, devices=devs, sub_batch=bad)
