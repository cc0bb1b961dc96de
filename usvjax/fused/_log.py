"""A branch-free float64 natural logarithm (< 1 ulp), for the fused engine's ``fast_trig`` option.

fdlibm 5.3's ``__ieee754_log`` (FreeBSD msun ``e_log.c``, read at commit 039ea811): x = 2^k (1 + f)
with sqrt(2)/2 < 1 + f < sqrt(2) (the high word's mantissa compared with 0x6a09e, i.e. adding
0x95f64 carries into bit 20 exactly when 1 + f >= sqrt(2), which halves it), s = f / (2 + f),
R(z) = Lg1 s^2 + ... + Lg7 s^14 (Remez on [0, 0.1716], error <= 2^-58.45) and

    log(x) = k ln2_hi - ((hfsq - (s (hfsq + R) + k ln2_lo)) - f),  hfsq = f^2 / 2,

e_log.c's "better accuracy" form (error < 1 ulp by its analysis). e_log.c takes two shorter forms
for |f| < 2^-20 and for f near 0 on [sqrt(2)/2, sqrt(2)); this code takes the form above for
every f, so that the lane loop has no branch (``tests/test_fused_log.py`` bounds the error against
``math.log`` over a sample that includes those ranges). Subnormals are scaled by 2^54 as e_log.c
does; 0, negative numbers, infinity and NaN give -inf, NaN, inf and NaN by selects.
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

from ._bits import f64_as_i64, i64_as_f64

INF, NAN = np.inf, np.nan
LN2_HI = 6.93147180369123816490e-01  # 3fe62e42 fee00000: k * LN2_HI exact for |k| < 2000
LN2_LO = 1.90821492927058770002e-10  # 3dea39ef 35793c76
TWO54 = 1.80143985094819840000e16
TINY = 2.2250738585072014e-308  # 2^-1022: the smallest normal number
LG1 = 6.666666666666735130e-01
LG2 = 3.999999999940941908e-01
LG3 = 2.857142874366239149e-01
LG4 = 2.222219843214978396e-01
LG5 = 1.818357216161805012e-01
LG6 = 1.531383769920937332e-01
LG7 = 1.479819860511658591e-01


@register_jitable(inline="always")
def log(x):
    """ln x for float64 x (module docstring), branch-free."""
    sub = x < TINY
    xs = x * TWO54 if sub else x
    bits = f64_as_i64(xs)
    hx = bits >> 32
    k = (hx >> 20) - 1023 - (54 if sub else 0)
    hx = hx & 0x000FFFFF
    i = (hx + 0x95F64) & 0x100000
    m = i64_as_f64(((hx | (i ^ 0x3FF00000)) << 32) | (bits & 0xFFFFFFFF))  # 1 + f (or its half)
    k = k + (i >> 20)
    f = m - 1.0
    s = f / (2.0 + f)
    dk = float(k)
    z = s * s
    w = z * z
    t1 = w * (LG2 + w * (LG4 + w * LG6))
    t2 = z * (LG1 + w * (LG3 + w * (LG5 + w * LG7)))
    r = t2 + t1
    hfsq = 0.5 * f * f
    y = dk * LN2_HI - ((hfsq - (s * (hfsq + r) + dk * LN2_LO)) - f)
    y = INF if x == INF else y
    y = -INF if x == 0.0 else y
    return NAN if (x < 0.0) | (x != x) else y
