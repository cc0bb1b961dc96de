"""Scalar helpers the generated kernels call (Numba ``register_jitable``: inlined by LLVM).

XLA semantics where Python's differ: NaN-propagating max/min, saturating float -> int, C
truncating integer division; bit casts (llvmlite ``bitcast``); Threefry-2x32 on uint32 held in
int64 (``jax._src.random.threefry2x32._threefry2x32_lowering``: key schedule with the constant
0x1BD11BDA, rotations (13, 15, 26, 6) and (17, 29, 16, 24), 20 rounds; Salmon et al., SC'11).

``psincos``: the branch-free polynomial sin and cos of ``usvjax.fused._trig`` (<= 1 ulp for
|x| <= ``_trig.LIMIT``; NaN beyond it); ``plog``: the branch-free log of ``usvjax.fused._log``.
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic, register_jitable

from ._bits import f64_as_i64 as _f64_as_i64  # noqa: F401  (the generated kernels import them from here)
from ._bits import i64_as_f64 as _i64_as_f64  # noqa: F401
from ._log import log
from ._trig import LIMIT, atan2, sincos

M32 = 0xFFFFFFFF
_NAN = np.nan
_INF = np.inf


@register_jitable
def _fmax(a, b):
    return a if (a > b or a != a) else b


@register_jitable
def _fmin(a, b):
    return a if (a < b or a != a) else b


@register_jitable
def _fsign(x):
    if x != x:
        return x
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else x)


@register_jitable
def _round_away(x):
    return math.copysign(math.floor(abs(x) + 0.5), x) if abs(x) < 4503599627370496.0 else x


@register_jitable
def _idiv(a, b):
    if b == 0:
        return -1
    q = abs(a) // abs(b)
    return q if (a >= 0) == (b > 0) else -q


@register_jitable
def _irem(a, b):
    if b == 0:
        return a
    r = abs(a) % abs(b)
    return r if a >= 0 else -r


@register_jitable
def _f2i(x, lo, hi):
    if x != x:
        return 0
    if x <= lo:
        return lo
    if x >= hi:
        return hi
    return int(x)


@register_jitable
def _srl64(x, s):
    if s >= 64:
        return 0
    return np.int64(np.uint64(x) >> np.uint64(s))


@register_jitable
def _u64_to_f(x):
    return float(np.uint64(x))


@intrinsic
def _sqrt(typingctx, x):
    """IEEE square root (``llvm.sqrt.f64``: NaN below 0; no libm call, so loops vectorise)."""
    sig = types.float64(types.float64)

    def codegen(context, builder, signature, args):
        fn = builder.module.declare_intrinsic("llvm.sqrt", [ir.DoubleType()])
        return builder.call(fn, args)

    return sig, codegen


@register_jitable(inline="always")
def _rotl(v, d):
    return ((v << d) | (v >> (32 - d))) & M32


@register_jitable(inline="always")
def _round4(x0, x1, r0, r1, r2, r3):
    x0 = (x0 + x1) & M32
    x1 = _rotl(x1, r0) ^ x0
    x0 = (x0 + x1) & M32
    x1 = _rotl(x1, r1) ^ x0
    x0 = (x0 + x1) & M32
    x1 = _rotl(x1, r2) ^ x0
    x0 = (x0 + x1) & M32
    x1 = _rotl(x1, r3) ^ x0
    return x0, x1


@register_jitable(inline="always")
def _threefry2x32(k1, k2, c1, c2):
    ks0, ks1 = k1, k2
    ks2 = k1 ^ k2 ^ 0x1BD11BDA
    x0 = (c1 + ks0) & M32
    x1 = (c2 + ks1) & M32
    x0, x1 = _round4(x0, x1, 13, 15, 26, 6)
    x0 = (x0 + ks1) & M32
    x1 = (x1 + ks2 + 1) & M32
    x0, x1 = _round4(x0, x1, 17, 29, 16, 24)
    x0 = (x0 + ks2) & M32
    x1 = (x1 + ks0 + 2) & M32
    x0, x1 = _round4(x0, x1, 13, 15, 26, 6)
    x0 = (x0 + ks0) & M32
    x1 = (x1 + ks1 + 3) & M32
    x0, x1 = _round4(x0, x1, 17, 29, 16, 24)
    x0 = (x0 + ks1) & M32
    x1 = (x1 + ks2 + 4) & M32
    x0, x1 = _round4(x0, x1, 13, 15, 26, 6)
    x0 = (x0 + ks2) & M32
    x1 = (x1 + ks0 + 5) & M32
    return x0, x1


@register_jitable(inline="always")
def _psincos(x):
    s, c = sincos(x)
    ok = abs(x) <= LIMIT  # beyond 2^20 pi/2 rad: NaN (the trajectory is flagged)
    return (s if ok else _NAN), (c if ok else _NAN)


@register_jitable(inline="always")
def _patan2(y, x):
    return atan2(y, x)


@register_jitable(inline="always")
def _plog(x):
    return log(x)
