"""sin and cos of a float64 array: the platform's (``"libm"``) or a branch-free polynomial.

XLA:CPU lowers ``jnp.sin``/``jnp.cos`` of float64 to one scalar call of the C library per
element (``studies/benchmark/probes/jax_trig.py``: ~35-50 ns per sin+cos pair), which is most
of a closed-loop step's cost. ``sincos_poly`` is plain arithmetic and selects, so XLA fuses and
vectorises it with the rest of the step (~3-5 ns per pair).

Algorithm (the same as the tuned Numba baseline, ``usvjax.bench._sincos``, which takes its
constants from here): Cody-Waite reduction by pi/2, n = rint(x 2/pi) and r + t = x - n pi/2 as a
double-double, pi/2 split into fdlibm's three 33-bit pieces ``PIO2_1..3`` and a tail ``PIO2_3T``
(n * piece exact for |n| < 2^20, the two further subtractions TwoSums); then FreeBSD msun's
minimax kernels ``__kernel_sin(r, t, 1)`` (k_sin.c) and ``__kernel_cos(r, t)`` (k_cos.c) on
[-pi/4, pi/4], coefficients of fdlibm 5.3, quadrant n mod 4 by selects. Error <= 1 ulp for
|x| <= ``LIMIT`` = 2^20 pi/2 (tested against extended-precision sinl/cosl in
``tests/test_numerics.py``); a heading beyond 1.6e6 rad is far outside any simulation here.

The two differ in the last bit for some arguments, so ``"polynomial"`` results are equal to
``"libm"`` results to rounding, not bit for bit (``simulation.trig``; default ``"libm"``).
"""

from __future__ import annotations

import jax.numpy as jnp

TRIG = ("libm", "polynomial")

LIMIT = 1.6470993291652855e06  # 2^20 pi/2: the range where the reduction is exact
INV_PIO2 = 6.36619772367581382433e-01  # 2/pi
PIO2_1 = 1.57079632673412561417e00  # first 33 bits of pi/2
PIO2_2 = 6.07710050630396597660e-11  # next 33 bits
PIO2_3 = 2.02226624871116645580e-21  # next 33 bits
PIO2_3T = 8.47842766036889956997e-32  # pi/2 - (PIO2_1 + PIO2_2 + PIO2_3)

S1 = -1.66666666666666324348e-01  # __kernel_sin (k_sin.c)
S2 = 8.33333333332248946124e-03
S3 = -1.98412698298579493134e-04
S4 = 2.75573137070700676789e-06
S5 = -2.50507602534068634195e-08
S6 = 1.58969099521155010221e-10

C1 = 4.16666666666666019037e-02  # __kernel_cos (k_cos.c)
C2 = -1.38888888888741095749e-03
C3 = 2.48015872894767294178e-05
C4 = -2.75573143513906633035e-07
C5 = 2.08757232129817482790e-09
C6 = -1.13596475577881948265e-11


def sincos_libm(x):
    """(sin x, cos x) by ``jnp.sin``/``jnp.cos`` (the platform's functions)."""
    c = jnp.cos(x)  # traced first, as the engine always did (the same program, op for op)
    return jnp.sin(x), c


def sincos_poly(x):
    """(sin x, cos x) of a float64 array, <= 1 ulp for |x| <= ``LIMIT``; arithmetic and selects only."""
    fn = jnp.rint(x * INV_PIO2)
    r0 = x - fn * PIO2_1  # exact (Sterbenz)
    w = fn * PIO2_2
    r1 = r0 - w  # TwoSum(r0, -w)
    bv = r1 - r0
    e1 = (r0 - (r1 - bv)) + (-w - bv)
    w = fn * PIO2_3
    r2 = r1 - w  # TwoSum(r1, -w)
    bv = r2 - r1
    e2 = (r1 - (r2 - bv)) + (-w - bv)
    tail = (e1 + e2) - fn * PIO2_3T
    r = r2 + tail  # Fast2Sum
    t = (r2 - r) + tail
    z = r * r
    w = z * z
    v = z * r
    ps = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6)
    s = r - ((z * (0.5 * t - v * ps) - t) - v * S1)  # k_sin.c, iy = 1
    pc = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6))
    hz = 0.5 * z
    w1 = 1.0 - hz
    c = w1 + (((1.0 - w1) - hz) + (z * pc - r * t))  # k_cos.c
    q = fn - 4.0 * jnp.floor(fn * 0.25)  # n mod 4 as a float: 0, 1, 2, 3
    swap = (q == 1.0) | (q == 3.0)
    sa, ca = jnp.where(swap, c, s), jnp.where(swap, s, c)
    return jnp.where(q >= 2.0, -sa, sa), jnp.where((q == 1.0) | (q == 2.0), -ca, ca)


def sincos_of(trig: str):
    """The (sin, cos) function of a ``simulation.trig`` choice."""
    return sincos_poly if trig == "polynomial" else sincos_libm
