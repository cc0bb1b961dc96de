"""Environmental disturbances tau_w = (tau_w1, tau_w2, tau_w3) acting on eq. (1).

Every kind is sampled once per integration step and held over that step (the four RK4 stages
see the same value). ``table`` is a given signal: per-segment values (S, 3), segment j covering
steps k with floor(k S / N) = j (N steps in the run), e.g. the worst case ``usvjax falsify``
found. The draw for step ``k`` of a trajectory depends only on that trajectory's key and ``k``
(counter-based Threefry, see ``draw``), so results do not depend on batch or chunk layout.
"""

from __future__ import annotations

import dataclasses
from typing import Annotated, NamedTuple

import jax
import jax.numpy as jnp
from jax.extend.random import threefry_2x32

from ..fields import Triples, finite, non_negative_finite, positive_finite, spec, triples

KINDS = ("none", "uniform", "gaussian", "gauss_markov", "bias", "step", "sine", "table")
RANGES = ("symmetric", "positive")


@dataclasses.dataclass(frozen=True)
class DisturbanceSpec:
    """Structural (static) disturbance choices.

    kind: one of ``KINDS``. ``uniform`` is the paper's ``rand(.)`` (interpretation 8).
    range: for ``uniform``: ``symmetric`` draws on [-A, A] (default), ``positive`` on [0, A]
        (MATLAB's ``A*rand``).
    """

    kind: Annotated[str, spec(doc="disturbance model", choices=KINDS)] = "uniform"
    range: Annotated[str, spec(doc="uniform on [-A, A] or [0, A]", choices=RANGES)] = "symmetric"


class DisturbanceParams(NamedTuple):
    """Traced disturbance numbers (scalars per trajectory).

    amplitude: A [N or N m]; bound of ``uniform``, standard deviation of ``gaussian`` and of the
        stationary ``gauss_markov`` process, level of ``bias`` and ``step``, amplitude of ``sine``.
    axis1, axis2, axis3: per-axis multipliers of A (surge, sway, yaw).
    hold: [s] a new random sample every ``hold`` seconds; 0 means every step.
    correlation_time: [s] time constant of ``gauss_markov``.
    step_time: [s] time at which ``step`` switches on.
    period: [s] period of ``sine``.
    table: [N, N, N m] for ``table``: (S, 3) values, row j held over segment j of S equal
        segments of the run (``()``, no leaf, for every other kind).
    """

    amplitude: Annotated[float, spec(non_negative_finite, "N, N m", "A: bound / std / level")] = 5.0
    axis1: Annotated[float, spec(finite, "", "surge multiplier of A")] = 1.0
    axis2: Annotated[float, spec(finite, "", "sway multiplier of A")] = 1.0
    axis3: Annotated[float, spec(finite, "", "yaw multiplier of A")] = 1.0
    hold: Annotated[float, spec(non_negative_finite, "s", "new sample every hold s (0: every step)")] = 0.0
    correlation_time: Annotated[float, spec(positive_finite, "s", "gauss_markov time constant")] = 10.0
    step_time: Annotated[float, spec(finite, "s", "switch-on time of step")] = 300.0
    period: Annotated[float, spec(positive_finite, "s", "period of sine")] = 10.0
    table: Annotated[Triples, spec(triples, "N, N, N m", "kind table: [tau_w1, tau_w2, tau_w3] per segment, "
                                   "S equal segments of the run", hidden_default=True)] = ()  # type: ignore[assignment]  # () = no table


class DisturbanceState(NamedTuple):
    """Disturbance memory: the Gauss-Markov value ``w`` (3,) [N, N, N m] and the random phases
    ``phase`` (3,) [rad] of ``sine``."""

    w: jnp.ndarray
    phase: jnp.ndarray


def _sample_index(k, dt, params: DisturbanceParams):
    """Index of the random sample used during step ``k`` (zero-order hold of ``hold`` s)."""
    held = jnp.floor((k + 0.5) * dt / jnp.where(params.hold > 0, params.hold, 1.0))
    return jnp.where(params.hold > 0, held, k).astype(jnp.uint32)


def _axes(params: DisturbanceParams, dtype):
    return jnp.stack([params.axis1, params.axis2, params.axis3]).astype(dtype)


def uses_noise(spec: DisturbanceSpec) -> bool:
    """Whether the kind draws random numbers every step."""
    return spec.kind in ("uniform", "gaussian", "gauss_markov")


def init(spec: DisturbanceSpec, params: DisturbanceParams, key, dtype) -> DisturbanceState:
    """Initial memory: the Gauss-Markov process starts in its stationary law; ``sine`` draws
    its phases once per trajectory."""
    zero = jnp.zeros((3,), dtype)
    w, phase = zero, zero
    if spec.kind == "gauss_markov":
        n = jax.random.normal(jax.random.fold_in(key, 0xFFFFFFFF), (3,), dtype)
        w = params.amplitude * _axes(params, dtype) * n
    if spec.kind == "sine":
        phase = jax.random.uniform(jax.random.fold_in(key, 0xFFFFFFFE), (3,), dtype) * (2 * jnp.pi)
    return DisturbanceState(w=w, phase=phase)


def draw_block(spec: DisturbanceSpec, params: DisturbanceParams, key, ks, dt, dtype, n_steps=None) -> jnp.ndarray:
    """The standard random numbers (K, 3) of steps ``ks`` (K,): U(-1, 1) (or U(0, 1) for
    ``range = "positive"``) for ``uniform``, N(0, 1) for ``gaussian`` and ``gauss_markov``,
    zeros for the deterministic kinds.

    Counter-based: the four 32-bit output words of the Threefry-2x32 blocks with inputs
    (i, 0) and (i, 1), under this trajectory's key, for each step's sample index i (= k, or
    the hold index). Each uniform
    carries 32 random bits, u = (word + 1/2) 2^-32; normals come from Box-Muller on pairs of
    uniforms. The values depend only on (key, i): not on batch layout, chunk size, device count
    or how many steps are drawn at once.

    ``table``: the table's rows of steps ``ks`` (K, 3), row floor(k S / n_steps) (the last row
    for the final sample k = n_steps), in integer arithmetic.
    """
    K = ks.shape[0]
    if spec.kind == "table":
        rows = params.table.shape[0]  # type: ignore[attr-defined]  # a traced (S, 3) array here
        seg = jnp.minimum((ks.astype(jnp.int32) * rows) // n_steps, rows - 1)
        return params.table[seg].astype(dtype)
    if not uses_noise(spec):
        return jnp.zeros((K, 3), dtype)
    i = _sample_index(ks, dt, params)
    # Two Threefry-2x32 blocks per sample, with inputs (x0, x1) = (i, 0) and (i, 1).
    # ``threefry_2x32`` pairs counts[p] with counts[p + n/2], so x0s come first, then x1s;
    # each output word then depends on (key, i, j) only, never on K.
    x0 = jnp.repeat(i, 2)
    x1 = jnp.tile(jnp.arange(2, dtype=jnp.uint32), K)
    y = threefry_2x32(jnp.asarray(key, jnp.uint32), jnp.concatenate([x0, x1]))
    words = jnp.stack([y[: 2 * K], y[2 * K :]], axis=-1).reshape(K, 4)  # (y0, y1) of block 0, 1
    u = (words.astype(dtype) + 0.5) * (1.0 / 4294967296.0)  # (K, 4) in (0, 1)
    if spec.kind == "uniform":
        return u[:, :3] if spec.range == "positive" else 2.0 * u[:, :3] - 1.0
    r12 = jnp.sqrt(-2.0 * jnp.log(u[:, 0]))
    r34 = jnp.sqrt(-2.0 * jnp.log(u[:, 2]))
    a12, a34 = 2.0 * jnp.pi * u[:, 1], 2.0 * jnp.pi * u[:, 3]
    return jnp.stack([r12 * jnp.cos(a12), r12 * jnp.sin(a12), r34 * jnp.cos(a34)], axis=-1)


def draw(spec: DisturbanceSpec, params: DisturbanceParams, key, k, dt, dtype) -> jnp.ndarray:
    """The standard random numbers (3,) of step ``k`` (see ``draw_block``)."""
    return draw_block(spec, params, key, jnp.reshape(jnp.asarray(k, jnp.int32), (1,)), dt, dtype)[0]


def sample(
    spec: DisturbanceSpec,
    params: DisturbanceParams,
    state: DisturbanceState,
    noise,
    t,
    dt,
    dtype,
) -> tuple[jnp.ndarray, DisturbanceState]:
    """Disturbance (3,) applied during the step starting at ``t`` [s], from that step's
    ``noise`` (see ``draw``). Returns the sample and the updated memory."""
    amp = params.amplitude * _axes(params, dtype)
    if spec.kind == "none":
        return jnp.zeros((3,), dtype), state
    if spec.kind == "bias":
        return amp, state
    if spec.kind == "step":
        return jnp.where(t >= params.step_time, amp, jnp.zeros_like(amp)), state
    if spec.kind == "sine":
        return amp * jnp.sin(2 * jnp.pi * t / params.period + state.phase), state
    if spec.kind in ("uniform", "gaussian"):
        return amp * noise, state
    if spec.kind == "table":  # the table's row of this step (draw_block): values in N, N, N m
        return noise, state
    if spec.kind == "gauss_markov":
        phi = jnp.exp(-dt / params.correlation_time)
        new = phi * state.w + jnp.sqrt(1.0 - phi * phi) * amp * noise
        return state.w, state._replace(w=new)
    raise ValueError(f"unknown disturbance kind {spec.kind!r}")
