"""Which leaves shared by every row of a batch ``simulate`` may take unbatched, bit for bit.

A leaf passed unbatched (``simulate(..., shared=flags)``) makes what depends on it alone a
scalar computed once instead of a ``(B,)`` array. For exactly rounded operations (IEEE
arithmetic, sqrt, comparisons, selects, data movement, integer ops: ``EXACT``) that gives every
element the bits it had. For the others it need not: XLA:CPU evaluates ``exp`` of a scalar with
other code than of a vector (the Gauss-Markov disturbance's ``exp(-dt/tau)`` moved in the last
bits, studies/benchmark/README.md, "Issue 23"), and a reduction or a product of matrices may sum
in another order when an operand's layout changes. So a leaf is allowed only where no operation
outside ``EXACT`` receives a value that depends on it and is unbatched (or, batched, holds more
than one number per row), and where no unbatched vector (more than one number per row) built from
it enters a batched operation: the Gauss-Markov disturbance's amplitudes ``A axis_i`` taken
unbatched as one (3,) vector moved last bits of its study in the snapshot (``.ci/snapshot.py``,
``dist_kinds``; each leaf alone did not), so unbatched values stay scalars per row where they meet
the rows. The test is on the jaxpr of the whole program (``jax.make_jaxpr``, the
batch of ``_MARK`` rows marking which values are batched), repeated without the leaves it
rejects until none is rejected.
"""

from __future__ import annotations

import functools

import jax

_MARK = 1048583
"""Rows of the batch the program is traced with (abstractly: nothing of that size is allocated): a
value is batched iff its shape has this size (a prime; a leaf whose row has it is never shared)."""

EXACT = frozenset(
    """abs add and argmax argmin bitcast_convert_type broadcast_in_dim ceil clamp concatenate
    convert_element_type copy copy_p device_put div dynamic_slice dynamic_update_slice eq
    expand_dims floor gather ge gt iota integer_pow is_finite le lt max min mul ne neg nextafter
    not optimization_barrier or pad population_count random_bits random_fold_in random_seed
    random_split random_unwrap random_wrap reduce_and reduce_max reduce_min reduce_or
    reduce_precision rem reshape rev round select_n shift_left shift_right_arithmetic
    shift_right_logical sign slice split sqrt square squeeze stack stop_gradient sub threefry2x32
    tile transpose xor""".split()
)
"""Primitives whose every output element has the same bits whatever the shapes of its operands
(correctly rounded or exact, elementwise or moving data)."""

_CALL_KEYS = ("jaxpr", "call_jaxpr", "fun_jaxpr")


def _batched(aval) -> bool:
    return _MARK in getattr(aval, "shape", ())


def _per_row_ndim(aval) -> int:
    shape = getattr(aval, "shape", ())
    return len(shape) - (1 if _MARK in shape else 0)


class _Flow:
    """Forward flow of leaf dependence (a bit mask per value) through a jaxpr and its sub-jaxprs,
    collecting in ``rejected`` the leaves that reach an operation outside ``EXACT`` unbatched."""

    def __init__(self) -> None:
        self.rejected = 0

    def jaxpr(self, jaxpr, masks: list[int]) -> list[int]:
        env: dict = {}

        def read(v):
            return env.get(v, 0) if hasattr(v, "aval") and not hasattr(v, "val") else 0

        for v, m in zip(jaxpr.invars, masks, strict=True):
            env[v] = m
        for eqn in jaxpr.eqns:
            ins = [read(v) for v in eqn.invars]
            outs = self.eqn(eqn, ins)
            for v, m in zip(eqn.outvars, outs, strict=True):
                env[v] = m
        return [read(v) for v in jaxpr.outvars]

    def closed(self, closed, masks):
        return self.jaxpr(getattr(closed, "jaxpr", closed), masks)

    def eqn(self, eqn, ins: list[int]) -> list[int]:
        name, p = eqn.primitive.name, eqn.params
        n_out = len(eqn.outvars)
        if any(_batched(getattr(v, "aval", None)) for v in eqn.outvars):
            for v, m in zip(eqn.invars, ins, strict=True):  # a vector that no row holds, spread over the rows
                aval = getattr(v, "aval", None)
                if m and not _batched(aval) and _per_row_ndim(aval) > 0:
                    self.rejected |= m
        if name in EXACT:
            return [functools.reduce(int.__or__, ins, 0)] * n_out
        if name == "scan":
            return self._loop(p["jaxpr"], p["num_consts"], p["num_carry"], ins)
        if name == "while":
            cn, bn = p["cond_nconsts"], p["body_nconsts"]
            cconst, bconst, carry = ins[:cn], ins[cn : cn + bn], ins[cn + bn :]
            while True:
                (pred,) = self.closed(p["cond_jaxpr"], cconst + carry)
                new = [a | b | pred for a, b in zip(carry, self.closed(p["body_jaxpr"], bconst + carry), strict=True)]
                if new == carry:
                    return carry
                carry = new
        if name == "cond":
            index, ops = ins[0], ins[1:]
            outs = [index] * n_out
            for br in p["branches"]:
                outs = [a | b for a, b in zip(outs, self.closed(br, ops), strict=True)]
            return outs
        sub = next((p[k] for k in _CALL_KEYS if k in p), None)
        if sub is not None and len(getattr(sub, "jaxpr", sub).invars) == len(ins):
            return self.closed(sub, ins)
        for v, m in zip(eqn.invars, ins, strict=True):  # outside EXACT: where the operand's form changed
            aval = getattr(v, "aval", None)
            if m and (sub is not None or not _batched(aval) or _per_row_ndim(aval) > 0):
                self.rejected |= m
        return [functools.reduce(int.__or__, ins, 0)] * n_out

    def _loop(self, body, n_consts: int, n_carry: int, ins: list[int]) -> list[int]:
        consts, carry, xs = ins[:n_consts], ins[n_consts : n_consts + n_carry], ins[n_consts + n_carry :]
        while True:
            outs = self.closed(body, consts + carry + xs)
            new = [a | b for a, b in zip(carry, outs[:n_carry], strict=True)]
            if new == carry:
                return outs
            carry = new


def rejected_leaves(fn, params, flags: tuple[bool, ...]) -> tuple[bool, ...]:
    """One flag per leaf of ``params`` (a batch: arrays or ``jax.ShapeDtypeStruct``s, rows first):
    True where the flagged (unbatched) leaf reaches an operation outside ``EXACT`` in a changed
    form in the jaxpr of ``fn(params, flags)`` (see the module)."""
    leaves, treedef = jax.tree.flatten(params)
    if any(_MARK in tuple(x.shape[1:]) for x in leaves):  # the mark would not tell rows apart
        return tuple(flags)
    avals = [
        jax.ShapeDtypeStruct(tuple(x.shape[1:]) if f else (_MARK, *x.shape[1:]), x.dtype)
        for x, f in zip(leaves, flags, strict=True)
    ]
    closed = jax.make_jaxpr(lambda *ls: fn(jax.tree.unflatten(treedef, list(ls)), flags))(*avals)
    flow = _Flow()
    masks = [(1 << i) if f else 0 for i, f in enumerate(flags)]
    flow.jaxpr(closed.jaxpr, masks)
    return tuple(bool(flow.rejected >> i & 1) for i in range(len(flags)))


def allowed_unbatched(fn, params, flags: tuple[bool, ...]) -> tuple[bool, ...] | None:
    """The leaves of ``flags`` that ``fn`` (``(params, flags)`` -> outputs, the leaves of ``flags``
    taken unbatched) may take unbatched and give every row's numbers bit for bit: ``flags`` without
    the rejected ones, re-tested until none is rejected. None when none is left."""
    while any(flags):
        bad = rejected_leaves(fn, params, flags)
        if not any(bad):
            return flags
        flags = tuple(f and not b for f, b in zip(flags, bad, strict=True))
    return None
