"""The scalar values of the translation: a variable's components, dtypes held as Python kinds,
literals and integer wrapping (see ``usvjax.fused._translate``); ``Base``: the line emitter."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

MASKS = {8: 0xFF, 16: 0xFFFF, 32: 0xFFFFFFFF}


class Unsupported(Exception):
    """The jaxpr holds something the translator has no rule for (``str``: what)."""


@dataclass
class Val:
    """A translated variable: the Python expressions (names or literals) of its components."""

    comps: list[str]
    shape: tuple[int, ...]
    dtype: np.dtype
    uniform: bool


def _kind(dtype) -> str:
    try:
        d = np.dtype(dtype)
    except TypeError:  # not a NumPy dtype, e.g. a typed PRNG key (key<fry>)
        raise Unsupported(f"dtype {dtype}") from None
    if d == np.bool_:
        return "b"
    if d == np.float64:
        return "f"
    if np.issubdtype(d, np.signedinteger):
        return "i"
    if np.issubdtype(d, np.unsignedinteger):
        return "u"
    raise Unsupported(f"dtype {d}")


def literal(x, dtype) -> str:
    """Python source of one scalar of ``dtype``."""
    k = _kind(dtype)
    if k == "b":
        return "True" if bool(x) else "False"
    if k in "iu":
        return str(int(x))
    v = float(x)
    if math.isnan(v):
        return "_NAN"
    if math.isinf(v):
        return "_INF" if v > 0 else "(-_INF)"
    return repr(v)


def wrap(expr: str, dtype) -> str:
    """``expr`` (an int64 value) wrapped to the width of the integer ``dtype``."""
    d = np.dtype(dtype)
    bits = d.itemsize * 8
    if bits == 64:
        return expr  # int64 arithmetic wraps; uint64 is held as its int64 bit pattern
    m = MASKS[bits]
    if _kind(d) == "u":
        return f"(({expr}) & {m})"
    half = 1 << (bits - 1)
    return f"(((({expr}) + {half}) & {m}) - {half})"


def _strides(shape):
    s, out = 1, []
    for n in reversed(shape):
        out.append(s)
        s *= n
    return tuple(reversed(out))


def _indices(shape):
    return list(np.ndindex(*shape)) if shape else [()]


def _flat(idx, shape) -> int:
    return int(sum(i * s for i, s in zip(idx, _strides(shape), strict=True)))


_ATOM = re.compile(r"^(-?[A-Za-z_][A-Za-z_0-9]*|\(-_INF\)|-?[0-9.eE+-]+|True|False)$")


def _is_atom(e: str) -> bool:
    return bool(_ATOM.match(e))


def _kind_safe(dtype):
    try:
        return _kind(dtype)
    except Unsupported:
        return None


class Base:
    """Source lines of one translated jaxpr: ``pre`` (uniform values) and ``body`` (per lane).

    ``hoist``: put uniform values into ``pre`` (else everything goes to ``body``).
    ``fast_trig``: sin/cos/atan2 by the polynomials of ``_trig``, log by ``_log``, instead of libm.
    """

    def __init__(self, hoist: bool = True, fast_trig: bool = False, prefix: str = "v"):
        self.pre: list[str] = []
        self.body: list[str] = []
        self.hoist = hoist
        self.fast_trig = fast_trig
        self.prefix = prefix
        self.n = 0
        self.indent = 0  # inside control flow (nothing hoisted there)
        self.primitives: set[str] = set()
        self.memo: dict = {}  # expression -> the local holding it (common subexpressions)

    # ---------------------------------------------------------------------------- plumbing
    def fresh(self) -> str:
        self.n += 1
        return f"{self.prefix}{self.n}"

    def line(self, text: str, uniform: bool) -> None:
        if uniform and self.hoist and self.indent == 0:
            self.pre.append(text)
        else:
            self.body.append("    " * self.indent + text)

    def assign(self, exprs: list[str], shape, dtype, uniform: bool) -> Val:
        base = self.fresh()
        names = []
        for i, e in enumerate(exprs):
            if _is_atom(e):  # a name or a literal: no new local
                names.append(e)
                continue
            key = (e, uniform and self.hoist)
            if self.indent == 0 and key in self.memo:  # the same pure expression: computed once
                names.append(self.memo[key])
                continue
            nm = f"{base}_{i}"
            self.line(f"{nm} = {e}", uniform)
            if self.indent == 0:
                self.memo[key] = nm
            names.append(nm)
        return Val(names, tuple(shape), np.dtype(dtype), uniform)

    def read(self, env: dict, atom) -> Val:
        from jax.extend.core import Literal

        if isinstance(atom, Literal):
            aval: Any = atom.aval
            arr = np.asarray(atom.val)
            comps = [literal(x, aval.dtype) for x in arr.reshape(-1)] or []
            return Val(comps, tuple(aval.shape), np.dtype(aval.dtype), True)
        return env[atom]

    def constant(self, value) -> Val:
        arr = np.asarray(value)
        if arr.size > 4096:
            raise Unsupported(f"a constant of {arr.size} elements")
        _kind(arr.dtype)
        return Val([literal(x, arr.dtype) for x in arr.reshape(-1)], arr.shape, arr.dtype, True)

    # ---------------------------------------------------------------------------- helpers
    def _bcast(self, v: Val, n: int) -> list[str]:
        if len(v.comps) == n:
            return v.comps
        if len(v.comps) == 1:
            return v.comps * n
        raise Unsupported(f"broadcast of shape {v.shape}")

    def _elementwise(self, fmt: str, ins: list[Val], aval, uniform, wrap_int=False) -> Val:
        n = int(np.prod(aval.shape)) if aval.shape else 1
        cols = [self._bcast(v, n) for v in ins]
        exprs = []
        for parts in zip(*cols, strict=True):
            e = fmt.format(*parts)
            if wrap_int and _kind(aval.dtype) in "iu":
                e = wrap(e, aval.dtype)
            exprs.append(e)
        return self.assign(exprs, aval.shape, aval.dtype, uniform)
