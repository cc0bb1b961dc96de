"""Spearman's rank correlation with an exact small-sample p-value (numpy and scipy only).

``rho`` is Spearman's (1904) coefficient, the Pearson correlation of the midranks (``scipy.stats.spearmanr``).
The two-sided p-value of independence:

- ``method="exact"`` (``n <= EXACT_MAX_N``): the permutation distribution of ``rho`` over all ``n!``
  pairings of the midranks (the null distribution conditional on the observed ranks, ties included),
  ``p = P(|rho_perm| >= |rho_obs|)``; Hollander, Wolfe & Chicken, "Nonparametric Statistical Methods"
  (3rd ed., 2014), ch. 8, the exact test of independence based on Spearman's rank correlation
  (with ties handled by conditioning on the midranks); Lehmann, "Nonparametrics" (1975), ch. 7.
  The comparison ``|rho_perm| >= |rho_obs|`` has a relative tolerance of ``1e-12`` so that pairings
  with the same ``|rho|`` in exact arithmetic all count.
- ``method="t"``: the t-distribution approximation ``t = rho sqrt((n - 2) / (1 - rho^2))`` with
  ``n - 2`` degrees of freedom (the p-value of ``scipy.stats.spearmanr``; Zar (1972), "Significance
  testing of the Spearman rank correlation coefficient", J. Amer. Statist. Assoc. 67, 578-580).

Fewer than 3 pairs or a constant input: ``rho`` and ``p`` NaN, ``method="none"``. The inputs must be
finite (dropping NaN pairs is the caller's job).
"""

from __future__ import annotations

import dataclasses
import functools
import itertools

import numpy as np
from scipy.stats import rankdata, spearmanr

EXACT_MAX_N = 9
"""Up to this many pairs the p-value enumerates all ``n!`` pairings (9! = 362 880)."""
RTOL = 1e-12


@dataclasses.dataclass(frozen=True)
class SpearmanResult:
    """Spearman's ``rho`` of ``n`` pairs, its two-sided ``pvalue`` and the ``method`` ("exact", "t", "none")."""

    rho: float
    pvalue: float
    n: int
    method: str


@functools.lru_cache(maxsize=EXACT_MAX_N + 1)
def _permutations(n: int) -> np.ndarray:
    """All ``n!`` permutations of ``range(n)``, one per row (int8, cached)."""
    return np.array(list(itertools.permutations(range(n))), dtype=np.int8).reshape(-1, n)


def _exact_p(rx: np.ndarray, ry: np.ndarray) -> float:
    """``P(|S_perm| >= |S_obs|)`` over all pairings, ``S = sum (rx - mean) (ry_perm - mean)``: ``rho`` up to
    the factor fixed by the marginal ranks, so the same event as ``|rho_perm| >= |rho_obs|``. Midranks
    are multiples of 1/2, so ``2 (r - mean)`` is an integer or half-integer and ``S`` is exact."""
    a = 2.0 * (rx - rx.mean())
    b = 2.0 * (ry - ry.mean())
    s_obs = abs(float(a @ b))
    s_perm = np.abs(b[_permutations(rx.size)] @ a)
    return float(np.count_nonzero(s_perm >= s_obs * (1.0 - RTOL))) / s_perm.size


def spearman(x, y) -> SpearmanResult:
    """Spearman's rank correlation of the paired samples ``x``, ``y`` (1-D, equal length, finite)."""
    x = np.asarray(x, dtype=np.float64).ravel()
    y = np.asarray(y, dtype=np.float64).ravel()
    if x.size != y.size:
        raise ValueError(f"spearman needs samples of equal length, got {x.size} and {y.size}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("spearman needs finite values (drop the NaN pairs first)")
    n = int(x.size)
    if n < 3 or np.all(x == x[0]) or np.all(y == y[0]):
        return SpearmanResult(float("nan"), float("nan"), n, "none")
    res = spearmanr(x, y)
    rho = float(res.statistic)
    if n <= EXACT_MAX_N:
        return SpearmanResult(rho, _exact_p(rankdata(x), rankdata(y)), n, "exact")
    return SpearmanResult(rho, float(res.pvalue), n, "t")
