"""Adjusted p-values for a family of tests (numpy only).

- ``holm``: Holm, S. (1979), "A simple sequentially rejective multiple test procedure", Scand. J.
  Statist. 6, 65-70; controls the family-wise error rate under any dependence. With the ``m`` p-values
  sorted, ``p_(1) <= ... <= p_(m)``, the adjusted value is ``max_{j <= i} min(1, (m - j + 1) p_(j))``
  (Wright, S. P. (1992), "Adjusted p-values for simultaneous inference", Biometrics 48, 1005-1013).
- ``benjamini_hochberg``: Benjamini, Y. & Hochberg, Y. (1995), "Controlling the false discovery rate:
  a practical and powerful approach to multiple testing", J. R. Statist. Soc. B 57, 289-300; controls
  the false discovery rate for independent (or positively dependent) tests. The adjusted value is
  ``min_{j >= i} min(1, m p_(j) / j)``.

Rejecting where the adjusted value is ``< alpha`` is the procedure at level ``alpha``. NaN entries
(tests not made) are passed through and do not count in the family size ``m``. Both results are
monotone in the p-values and capped at 1; ties get equal adjusted values.
"""

from __future__ import annotations

import numpy as np


def _prepare(p) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(p as float64, indices of the finite entries sorted by p, their sorted values)``."""
    p = np.asarray(p, dtype=np.float64)
    flat = p.ravel()
    ok = ~np.isnan(flat)
    if np.any((flat[ok] < 0) | (flat[ok] > 1)):
        raise ValueError("p-values must lie in [0, 1] (NaN for a test not made)")
    idx = np.flatnonzero(ok)
    idx = idx[np.argsort(flat[idx], kind="stable")]
    return p, idx, flat[idx]


def holm(p) -> np.ndarray:
    """Holm's step-down adjusted p-values of ``p`` (any shape; NaN passed through)."""
    p, idx, ps = _prepare(p)
    m = ps.size
    adj = np.minimum(1.0, np.maximum.accumulate((m - np.arange(m)) * ps)) if m else ps
    out = np.full(p.size, np.nan)
    out[idx] = adj
    return out.reshape(p.shape)


def benjamini_hochberg(p) -> np.ndarray:
    """Benjamini-Hochberg step-up adjusted p-values of ``p`` (any shape; NaN passed through)."""
    p, idx, ps = _prepare(p)
    m = ps.size
    adj = np.minimum(1.0, np.minimum.accumulate((m * ps / np.arange(1, m + 1))[::-1])[::-1]) if m else ps
    out = np.full(p.size, np.nan)
    out[idx] = adj
    return out.reshape(p.shape)
