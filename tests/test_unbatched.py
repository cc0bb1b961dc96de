"""Leaves shared by every row passed unbatched (``simulate(..., shared=...)``, ``batch.run(...,
shared=...)``): which ones the analysis admits, and that the admitted ones give every row's
numbers bit for bit, over every controller and vessel and the sea."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import usvjax
from usvjax import config as cfg
from usvjax.batch import trajectory_keys, unbatched_leaves
from usvjax.metrics import Statistics
from usvjax.simulate import allowed_unbatched, shared_leaves
from usvjax.simulate._unbatched import rejected_leaves


def _vmapped(f):
    """``f(p, x)`` for one row, as the engine calls it: vmapped, the flagged leaves of ``p`` unbatched
    (``x``, a row value, never)."""

    def fn(p, flags):
        axes = jax.tree.unflatten(jax.tree.structure(p), [None if s else 0 for s in flags])
        return jax.vmap(lambda q: f(q, q["x"]), in_axes=(axes,))(p)

    return fn


P = {"a": jnp.full(6, 1.5), "b": jnp.full(6, -0.25), "x": jnp.linspace(0.5, 2.0, 6)}  # leaves a, b, x
ALL = (True, True, False)


def test_exact_arithmetic_is_allowed():
    fn = _vmapped(lambda p, x: jnp.sqrt(p["a"] * x + p["b"] / x) - jnp.maximum(p["a"], x))
    assert rejected_leaves(fn, P, ALL) == (False, False, False)
    assert allowed_unbatched(fn, P, ALL) == ALL


@pytest.mark.parametrize("op", [jnp.exp, jnp.sin, jnp.log, jnp.tanh, lambda v: v**0.5])
def test_a_transcendental_of_a_shared_leaf_alone_is_rejected(op):
    fn = _vmapped(lambda p, x: op(p["a"]) * x + p["b"])  # op(a) would be a scalar: other code than per row
    assert rejected_leaves(fn, P, ALL) == (True, False, False)
    assert allowed_unbatched(fn, P, ALL) == (False, True, False)


def test_a_transcendental_of_a_row_value_is_allowed():
    fn = _vmapped(lambda p, x: jnp.exp(p["a"] * x) + jnp.sin(x - p["b"]))  # per row in both programs
    assert rejected_leaves(fn, P, ALL) == (False, False, False)


def test_an_unbatched_vector_spread_over_the_rows_is_rejected():
    """``a [1, b]`` unbatched is one vector for all rows; times a row value it is rejected (the
    Gauss-Markov amplitudes moved last bits so), each scalar times a row value is not."""
    fn = _vmapped(lambda p, x: (p["a"] * jnp.stack([1.0, p["b"]])) * x)
    assert rejected_leaves(fn, P, ALL) == (True, True, False)
    scalars = _vmapped(lambda p, x: jnp.stack([p["a"] * x, p["a"] * p["b"] * x]))
    assert rejected_leaves(scalars, P, ALL) == (False, False, False)


def test_matrix_products_and_sums_over_a_row_vector_are_rejected():
    def dot(p, x):
        m = jnp.stack([jnp.stack([p["a"], p["b"]]), jnp.stack([p["b"], p["a"]])])
        return m @ jnp.stack([x, 2.0 * x])

    def summed(p, x):
        return jnp.sum(jnp.stack([p["a"] * x, p["b"] * x, x]))  # a sum over a per-row vector

    assert rejected_leaves(_vmapped(dot), P, ALL) == (True, True, False)
    assert rejected_leaves(_vmapped(summed), P, ALL) == (True, True, False)


@pytest.mark.parametrize("where", ["scan", "while", "cond"])
def test_control_flow_bodies_are_searched(where):
    def f(p, x):
        if where == "scan":
            return jax.lax.scan(lambda c, _: (c + jnp.exp(p["a"]), None), x, None, length=3)[0] + p["b"]
        if where == "while":
            return jax.lax.while_loop(lambda c: c[0] < 3, lambda c: (c[0] + 1, c[1] * jnp.cos(p["a"])), (0, x))[1]
        # a predicate of shared leaves stays a cond (a per-row one becomes a select of both
        # branches with every operand spread over the rows: then log(a) is per row in both programs)
        return jax.lax.cond(p["b"] < 0.0, lambda: jnp.log(p["a"]) * x, lambda: x) + p["b"]

    assert rejected_leaves(_vmapped(f), P, ALL)[0]
    assert allowed_unbatched(_vmapped(f), P, ALL) == (False, True, False)


def test_a_carry_that_mixes_a_transcendental_back_in_is_rejected():
    """The loop carry's dependence reaches its fixpoint: ``b`` enters the carry in one iteration
    and meets ``exp`` of a carry that holds no row value in the next."""

    def f(p, x):
        def body(c, _):
            return (jnp.exp(c[1]), p["b"]), None

        return jax.lax.scan(body, (x, 0.0), None, length=2)[0][0]

    assert rejected_leaves(_vmapped(f), P, ALL) == (False, True, False)


def test_bit_for_bit_on_a_function_the_analysis_admits():
    """The admitted leaves taken unbatched give the same bits as the batched program."""

    def f(p, x):
        y = p["a"] * x + jnp.exp(-x / (1.0 + p["b"] ** 2))  # exp of a row value: per row in both
        return jnp.sin(y) * p["a"] / (x + p["b"])

    flags = allowed_unbatched(_vmapped(f), P, ALL)
    assert flags == ALL
    p1 = {"a": P["a"][0], "b": P["b"][0], "x": P["x"]}
    one = jax.jit(lambda p: jax.vmap(lambda q: f(q, q["x"]), in_axes=({"a": None, "b": None, "x": 0},))(p))(p1)
    batched = jax.jit(lambda p: jax.vmap(lambda q: f(q, q["x"]))(p))(P)
    np.testing.assert_array_equal(np.asarray(one), np.asarray(batched))


# --- the engine ------------------------------------------------------------------------------------

CASES = {
    "paper": {},
    "los": {"controller": {"kind": "los"}},
    "backstepping": {"controller": {"kind": "backstepping"}},
    "smc": {"controller": {"kind": "smc"}},
    "cybership2": {"vessel": {"kind": "cybership2"}},
    "otter": {"vessel": {"kind": "otter"}},
    "gauss_markov": {"current": {"kind": "gauss_markov"}},
    "sea": {"current": {"kind": "constant"}, "wind": {"kind": "gusts"}, "waves": {"kind": "jonswap"}},
}
FAST = ("paper",)


def _batch(case: str):
    raw = {"simulation": {"duration": 12.0}, **CASES[case]}
    r = cfg.resolve(raw)
    values = dict(r.values)
    params = cfg.build_params(values, trajectory_keys(3, np.arange(4)))
    return cfg.build_structure(r.values), params


def _paths(params) -> list[str]:
    return [jax.tree_util.keystr(k) for k, _ in jax.tree_util.tree_flatten_with_path(params)[0]]


@pytest.mark.parametrize(
    "case", [pytest.param(c, marks=() if c in FAST else pytest.mark.slow) for c in CASES]
)  # every controller and vessel, the Gauss-Markov current (exp of its time constants) and the sea
def test_shared_leaves_unbatched_give_every_row_bit_for_bit(case):
    structure, params = _batch(case)
    flags = shared_leaves(params)
    assert flags is not None and sum(flags) > 10  # the rows differ only in their keys
    used = unbatched_leaves(structure, params, Statistics(), None, flags)
    batched, _ = usvjax.batch.run(structure, params, Statistics())
    shared, _ = usvjax.batch.run(structure, params, Statistics(), shared=flags)
    for c in batched:
        np.testing.assert_array_equal(shared[c], batched[c], err_msg=c)
    assert len(np.unique(batched["e_rms"])) == 4  # four different rows
    paths = dict(zip(_paths(params), used or (False,) * len(flags), strict=True))
    if case == "paper":
        assert paths[".gains.k1"] and paths[".nominal.m11"]  # the lever is used, not only allowed
    if case == "gauss_markov":  # its exp(-dt/tau) of a scalar moved last bits (studies/benchmark, "Issue 23")
        taus = [p for p in paths if p.startswith(".env.current") and "time" in p]
        assert taus and not any(paths[p] for p in taus)


def test_a_claim_the_batch_does_not_hold_is_not_used():
    """``shared`` names a leaf that varies in this batch: it stays batched, the rows are right."""
    r = cfg.resolve({"simulation": {"duration": 12.0}})
    values = dict(r.values)
    values["controller.k1"] = np.linspace(0.05, 0.2, 4)
    params = cfg.build_params(values, trajectory_keys(3, np.arange(4)))
    structure = cfg.build_structure(r.values)
    everything = (True,) * len(jax.tree.leaves(params))
    used = unbatched_leaves(structure, params, Statistics(), None, everything)
    assert used is not None
    paths = dict(zip(_paths(params), used, strict=True))
    assert not paths[".gains.k1"] and not paths[".key"] and paths[".gains.k2"]
    claimed, _ = usvjax.batch.run(structure, params, Statistics(), shared=everything)
    plain, _ = usvjax.batch.run(structure, params, Statistics())
    for c in plain:
        np.testing.assert_array_equal(claimed[c], plain[c], err_msg=c)
