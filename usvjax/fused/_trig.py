"""A branch-free float64 sin/cos pair (<= 1 ulp for |x| <= LIMIT), for the fused engine's
``fast_trig`` option.

Cody-Waite reduction by pi/2 with fdlibm's three 33-bit pieces of pi/2 (pio2_1, pio2_2, pio2_3,
pio2_3t of FreeBSD msun e_rem_pio2.c) kept as a double-double, then FreeBSD msun's minimax kernels
``__kernel_sin(x, y, 1)`` and ``__kernel_cos(x, y)`` on [-pi/4, pi/4] (coefficients of fdlibm 5.3,
FreeBSD k_sin.c and k_cos.c); the quadrant n mod 4 selects and signs them without branches, so
LLVM vectorises a loop of them. The same code as the benchmark's hand-tuned kernel
(``benchmarks/_sincos.py``: the package cannot import the benchmark folder, which is not part of
the wheel). Valid for |x| <= LIMIT = 2^20 pi/2; the caller (``_helpers._psincos``) returns
NaN beyond it (the trajectory is then flagged as diverged).
"""

from __future__ import annotations

import math

from numba.extending import register_jitable

LIMIT = 1.6470993291652855e06  # 2^20 pi/2: the range where the reduction is exact
INV_PIO2 = 6.36619772367581382433e-01  # 2/pi
PIO2_1 = 1.57079632673412561417e00  # first 33 bits of pi/2
PIO2_2 = 6.07710050630396597660e-11  # next 33 bits
PIO2_3 = 2.02226624871116645580e-21  # next 33 bits
PIO2_3T = 8.47842766036889956997e-32  # pi/2 - (PIO2_1 + PIO2_2 + PIO2_3)
ROUND = 6755399441055744.0  # 1.5 * 2^52: x + ROUND - ROUND rounds x to an integer (|x| < 2^51)

S1 = -1.66666666666666324348e-01  # __kernel_sin
S2 = 8.33333333332248946124e-03
S3 = -1.98412698298579493134e-04
S4 = 2.75573137070700676789e-06
S5 = -2.50507602534068634195e-08
S6 = 1.58969099521155010221e-10

C1 = 4.16666666666666019037e-02  # __kernel_cos
C2 = -1.38888888888741095749e-03
C3 = 2.48015872894767294178e-05
C4 = -2.75573143513906633035e-07
C5 = 2.08757232129817482790e-09
C6 = -1.13596475577881948265e-11


@register_jitable
def reduce_pio2(x):
    """(n, r, t): n = rint(x 2/pi) as a float, r + t = x - n pi/2 (double-double)."""
    fn = (x * INV_PIO2 + ROUND) - ROUND
    r0 = x - fn * PIO2_1  # exact: fn * PIO2_1 is exact and close to x
    w = fn * PIO2_2  # exact
    r1 = r0 - w  # TwoSum(r0, -w)
    bv = r1 - r0
    e1 = (r0 - (r1 - bv)) + (-w - bv)
    w = fn * PIO2_3  # exact
    r2 = r1 - w  # TwoSum(r1, -w)
    bv = r2 - r1
    e2 = (r1 - (r2 - bv)) + (-w - bv)
    tail = (e1 + e2) - fn * PIO2_3T
    r = r2 + tail  # Fast2Sum: |tail| << |r2|
    t = (r2 - r) + tail
    return fn, r, t


@register_jitable
def kernel_sin(x, y):
    """sin(x + y) on [-pi/4, pi/4], |y| << |x| (FreeBSD k_sin.c with iy = 1)."""
    z = x * x
    w = z * z
    r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6)
    v = z * x
    return x - ((z * (0.5 * y - v * r) - y) - v * S1)


@register_jitable
def kernel_cos(x, y):
    """cos(x + y) on [-pi/4, pi/4], |y| << |x| (FreeBSD k_cos.c)."""
    z = x * x
    w = z * z
    r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6))
    hz = 0.5 * z
    w = 1.0 - hz
    return w + (((1.0 - w) - hz) + (z * r - x * y))


@register_jitable
def sincos(x):
    """(sin x, cos x) of a float64, <= 1 ulp for |x| <= LIMIT; branch-free."""
    fn, r, t = reduce_pio2(x)
    s = kernel_sin(r, t)
    c = kernel_cos(r, t)
    q = int(fn) & 3
    swap = (q & 1) != 0
    sa = c if swap else s
    ca = s if swap else c
    sn = -sa if (q & 2) != 0 else sa
    cs = -ca if ((q + 1) & 2) != 0 else ca
    return sn, cs


# atan: fdlibm 5.3 s_atan.c (Sun Microsystems 1993; the copy read: github gliptic/liero
# src/tl/fdlibm/s_atan.c); its five argument intervals chosen by selects, one division.
ATANHI = (
    4.63647609000806093515e-01,  # atan(0.5) hi
    7.85398163397448278999e-01,  # atan(1.0) hi
    9.82793723247329054082e-01,  # atan(1.5) hi
    1.57079632679489655800e00,  # atan(inf) hi
)
ATANLO = (
    2.26987774529616870924e-17,
    3.06161699786838301793e-17,
    1.39033110312309984516e-17,
    6.12323399573676603587e-17,
)
AT0 = 3.33333333333329318027e-01  # aT[0..10]
AT1 = -1.99999999998764832476e-01
AT2 = 1.42857142725034663711e-01
AT3 = -1.11111104054623557880e-01
AT4 = 9.09088713343650656196e-02
AT5 = -7.69187620504482999495e-02
AT6 = 6.66107313738753120669e-02
AT7 = -5.83357013379057348645e-02
AT8 = 4.97687799461593236017e-02
AT9 = -3.65315727442169155270e-02
AT10 = 1.62858201153657823623e-02
PI = 3.1415926535897931160e00  # fdlibm e_atan2.c: pi and pi_lo
PI_LO = 1.2246467991473531772e-16


@register_jitable(inline="always")
def atan_abs(a):
    """atan(a) for a >= 0 (or NaN): s_atan.c's reduction and polynomial, branch-free."""
    i0 = a >= 0.4375
    i1 = a >= 0.6875
    i2 = a >= 1.1875
    i3 = a >= 2.4375
    i3 = i3 | (a != a)
    num = a
    den = 1.0
    num = (2.0 * a - 1.0) if i0 else num
    den = (2.0 + a) if i0 else den
    num = (a - 1.0) if i1 else num
    den = (a + 1.0) if i1 else den
    num = (a - 1.5) if i2 else num
    den = (1.0 + 1.5 * a) if i2 else den
    num = -1.0 if i3 else num
    den = a if i3 else den
    x = num / den
    z = x * x
    w = z * z
    s1 = z * (AT0 + w * (AT2 + w * (AT4 + w * (AT6 + w * (AT8 + w * AT10)))))
    s2 = w * (AT1 + w * (AT3 + w * (AT5 + w * (AT7 + w * AT9))))
    hi = ATANHI[0]
    lo = ATANLO[0]
    hi = ATANHI[1] if i1 else hi
    lo = ATANLO[1] if i1 else lo
    hi = ATANHI[2] if i2 else hi
    lo = ATANLO[2] if i2 else lo
    hi = ATANHI[3] if i3 else hi
    lo = ATANLO[3] if i3 else lo
    reduced = hi - ((x * (s1 + s2) - lo) - x)
    direct = x - x * (s1 + s2)
    return reduced if i0 else direct


@register_jitable(inline="always")
def atan2(y, x):
    """atan2(y, x) as fdlibm e_atan2.c forms it from atan(|y / x|) and the signs (x = +-0 and
    y = +-0 included; both infinite: NaN), branch-free."""
    q = abs(y) / abs(x)
    q = 0.0 if y == 0.0 else q
    z = atan_abs(q)
    y_neg = math.copysign(1.0, y) < 0.0
    x_neg = math.copysign(1.0, x) < 0.0
    right = -z if y_neg else z
    left = ((z - PI_LO) - PI) if y_neg else (PI - (z - PI_LO))
    r = left if x_neg else right
    return math.copysign(ATANHI[3], y) if (x == 0.0 and y != 0.0) else r  # x = +-0: +-pi/2
