"""The search space: unconstrained parameters theta in R^D mapped to values inside the bounds.

theta = [disturbance (segments x 3, row-major: segment j, axis i) | box keys (in the order of
``[falsify.space]``)]. The disturbance on axis i during segment j is ``A_i tanh(theta)`` with
``A_i = disturbance.amplitude x axis_i``, so abs(tau_w,i) <= A_i by construction; a box key is
``low + (high - low) sigmoid(theta)``. The same map runs on NumPy (the values a candidate is
simulated and written with) and inside a program (``jax.numpy``, for the gradient).
"""

from __future__ import annotations

import dataclasses

import numpy as np

THETA_MAX = 6.0
"""The gradient's projection: abs(theta) <= 6 (tanh(6) = 1 - 1.2e-5 of the bound)."""


@dataclasses.dataclass(frozen=True)
class SearchSpace:
    """``segments`` disturbance segments (0: the disturbance is not searched) with bounds
    ``amplitude`` (3,), and ``box`` ``{key: (low, high)}``."""

    segments: int
    amplitude: tuple[float, float, float]
    box: tuple[tuple[str, float, float], ...] = ()

    @property
    def n_signal(self) -> int:
        return 3 * self.segments

    @property
    def dim(self) -> int:
        return self.n_signal + len(self.box)

    @property
    def names(self) -> list[str]:
        """Names of the physical values, in theta's order: ``w{i}_seg{j}`` then the box keys."""
        sig = [f"w{i + 1}_seg{j:02d}" for j in range(self.segments) for i in range(3)]
        return sig + [k for k, _, _ in self.box]

    def values(self, theta, xp=np) -> dict:
        """``{"disturbance.table": (N, S, 3), box key: (N,)}`` of candidates ``theta`` (N, D)."""
        out = {}
        if self.segments:
            A = xp.asarray(self.amplitude, dtype=np.float64)
            sig = theta[:, : self.n_signal].reshape(theta.shape[0], self.segments, 3)
            out["disturbance.table"] = A * xp.tanh(sig)
        for c, (k, lo, hi) in enumerate(self.box):
            z = theta[:, self.n_signal + c]
            out[k] = lo + (hi - lo) * (1.0 / (1.0 + xp.exp(-z)))
        return out

    def physical(self, theta) -> np.ndarray:
        """The physical values (N, D) of ``theta`` (NumPy), in ``names`` order."""
        theta = np.asarray(theta, dtype=np.float64)
        v = self.values(theta)
        cols = [v["disturbance.table"].reshape(theta.shape[0], -1)] if self.segments else []
        cols += [v[k][:, None] for k, _, _ in self.box]
        return np.concatenate(cols, axis=1) if cols else np.zeros((theta.shape[0], 0))

    def values_of_physical(self, x) -> dict:
        """``values`` from physical values (N, D) (the random search draws these directly)."""
        x = np.asarray(x, dtype=np.float64)
        out = {}
        if self.segments:
            out["disturbance.table"] = x[:, : self.n_signal].reshape(x.shape[0], self.segments, 3)
        for c, (k, _, _) in enumerate(self.box):
            out[k] = x[:, self.n_signal + c]
        return out

    def uniform(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` physical points (n, D) uniform in the bounded space."""
        A = np.tile(np.asarray(self.amplitude, dtype=np.float64), self.segments)
        sig = rng.uniform(-1.0, 1.0, (n, self.n_signal)) * A
        box = [rng.uniform(lo, hi, (n, 1)) for _, lo, hi in self.box]
        return np.concatenate([sig, *box], axis=1)

    def theta_of_physical(self, x) -> np.ndarray:
        """The inverse map (clipped to abs(theta) <= THETA_MAX)."""
        x = np.asarray(x, dtype=np.float64)
        A = np.tile(np.asarray(self.amplitude, dtype=np.float64), self.segments)
        u = np.divide(x[:, : self.n_signal], A, out=np.zeros_like(x[:, : self.n_signal]), where=A > 0)
        th = [np.arctanh(np.clip(u, -np.tanh(THETA_MAX), np.tanh(THETA_MAX)))]
        for c, (_, lo, hi) in enumerate(self.box):
            p = np.clip((x[:, self.n_signal + c] - lo) / (hi - lo), 1e-12, 1 - 1e-12)
            th.append(np.clip(np.log(p / (1 - p)), -THETA_MAX, THETA_MAX)[:, None])
        return np.concatenate(th, axis=1)


def space_of(spec: dict, values: dict) -> SearchSpace:
    """The search space of a parsed ``[falsify]`` section on a resolved config's ``values``."""
    a = values["disturbance.amplitude"]
    amp = tuple(abs(float(a * values[f"disturbance.axis{i}"])) for i in (1, 2, 3))
    box = tuple((k, lo, hi) for k, (lo, hi) in spec["space"].items())
    return SearchSpace(spec["segments"] if spec["disturbance"] else 0, amp, box)  # type: ignore[arg-type]  # amp: axes 1, 2, 3
