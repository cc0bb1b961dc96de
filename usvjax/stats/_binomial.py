"""Confidence intervals of a binomial proportion ``k / n`` (numpy and scipy only).

- ``wilson``: the score interval of Wilson, E. B. (1927), "Probable inference, the law of succession,
  and statistical inference", J. Amer. Statist. Assoc. 22, 209-212: the set of ``p`` with
  ``|k/n - p| <= z sqrt(p (1 - p) / n)``, i.e. ``(p_hat + z^2/(2n) -+ z sqrt(p_hat (1 - p_hat)/n +
  z^2/(4 n^2))) / (1 + z^2/n)`` (no continuity correction; Brown, Cai & DasGupta (2001), "Interval
  estimation for a binomial proportion", Statist. Sci. 16, 101-133, eq. 4). Its coverage is close to
  the nominal level on average over ``p`` but not at least the level for every ``p``.
- ``clopper_pearson``: the "exact" interval of Clopper, C. J. & Pearson, E. S. (1934), "The use of
  confidence or fiducial limits illustrated in the case of the binomial", Biometrika 26, 404-413:
  the bounds solve ``P(X >= k | p_lo) = alpha/2`` and ``P(X <= k | p_hi) = alpha/2`` for
  ``X ~ Bin(n, p)``, i.e. ``p_lo = B^-1(alpha/2; k, n - k + 1)``, ``p_hi = B^-1(1 - alpha/2; k + 1,
  n - k)`` with ``B^-1`` the beta quantile (Brown, Cai & DasGupta 2001, sec. 2.1); ``p_lo = 0`` at
  ``k = 0`` and ``p_hi = 1`` at ``k = n``. Its coverage is at least the level for every ``p``.

Both contain the point estimate ``k / n`` exactly in float64 (the computed bounds are widened to it
where rounding would exclude it). ``n == 0`` gives NaN bounds.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.special import betaincinv, ndtri

Z95 = 1.959963984540054
"""The two-sided 95 % standard normal quantile, ``ndtri(0.975)`` (the value every summary used)."""

ALTERNATIVES = ("two-sided", "less", "greater")


def _z(level: float) -> float:
    """Two-sided standard normal quantile ``Phi^-1(1/2 + level/2)`` (``Z95`` at 0.95, the same float)."""
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must lie in (0, 1), got {level!r}")
    return Z95 if level == 0.95 else float(ndtri(0.5 + level / 2))


def wilson(k, n, level: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """Wilson score interval ``(lo, hi)`` of ``k`` successes in ``n`` trials (broadcast arrays) at
    two-sided ``level``; ``lo <= k/n <= hi`` holds exactly; NaN where ``n == 0``."""
    z = _z(level)
    k = np.asarray(k, dtype=np.float64)
    n = np.asarray(n, dtype=np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = k / n
        denom = 1.0 + z * z / n
        centre = (p + z * z / (2 * n)) / denom
        half = z / denom * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    # the bounds at k = 0 and k = n are p itself in exact arithmetic; rounding can put them a few ulp
    # on the wrong side of p, so they are widened to p (a no-op wherever they already contain p)
    lo = np.minimum(np.clip(centre - half, 0.0, 1.0), p)
    hi = np.maximum(np.clip(centre + half, 0.0, 1.0), p)
    return lo, hi


def clopper_pearson(k, n, level: float = 0.95, alternative: str = "two-sided") -> tuple[np.ndarray, np.ndarray]:
    """Clopper-Pearson interval ``(lo, hi)`` of ``k`` successes in ``n`` trials (broadcast arrays).

    ``alternative="two-sided"``: each tail ``(1 - level)/2``; ``"less"``: ``(0, upper one-sided bound
    at level)``; ``"greater"``: ``(lower one-sided bound at level, 1)``. NaN where ``n == 0``."""
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must lie in (0, 1), got {level!r}")
    if alternative not in ALTERNATIVES:
        raise ValueError(f"alternative must be one of {ALTERNATIVES}, got {alternative!r}")
    k = np.asarray(k, dtype=np.float64)
    n = np.asarray(n, dtype=np.float64)
    k, n = np.broadcast_arrays(k, n)
    if np.any((k < 0) | (k > n)):
        raise ValueError("clopper_pearson needs 0 <= k <= n")
    tail = (1.0 - level) / 2 if alternative == "two-sided" else 1.0 - level
    with np.errstate(invalid="ignore", divide="ignore"):
        p = k / n
        # betaincinv(a, b, y) is the beta quantile; a or b = 0 (k = 0, k = n) is handled below
        lo = np.where(k > 0, betaincinv(np.maximum(k, 1.0), n - k + 1, tail), 0.0)
        hi = np.where(k < n, betaincinv(k + 1, np.maximum(n - k, 1.0), 1.0 - tail), 1.0)
    if alternative == "less":
        lo = np.zeros_like(p)
    elif alternative == "greater":
        hi = np.ones_like(p)
    lo = np.where(n > 0, np.minimum(lo, p), np.nan)
    hi = np.where(n > 0, np.maximum(hi, p), np.nan)
    return lo, hi


@dataclasses.dataclass(frozen=True)
class ProportionResult:
    """A proportion ``rate = k / n`` with its Wilson and Clopper-Pearson intervals at ``level``."""

    k: int
    n: int
    rate: float
    level: float
    wilson_lo: float
    wilson_hi: float
    cp_lo: float
    cp_hi: float


def proportion(k: int, n: int, level: float = 0.95) -> ProportionResult:
    """``k`` successes in ``n`` trials (scalars): rate and both two-sided intervals (NaN when ``n == 0``)."""
    k, n = int(k), int(n)
    if not 0 <= k <= n:
        raise ValueError(f"proportion needs 0 <= k <= n, got k={k}, n={n}")
    w_lo, w_hi = wilson(k, n, level)
    c_lo, c_hi = clopper_pearson(k, n, level)
    rate = k / n if n else float("nan")
    return ProportionResult(k, n, rate, float(level), float(w_lo), float(w_hi), float(c_lo), float(c_hi))
