"""The hot loop: one jitted ``lax.scan`` over time with the whole batch inside.

Observers accumulate statistics inside the scan, so memory is O(batch), not O(batch x steps).
Optional recording keeps a decimated time series (every ``every`` steps) of chosen channels.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any, Protocol

import jax
import jax.numpy as jnp

from ..controller import AbstractController, Truth
from ..model import thrusters as thr
from ..runtime import fusion_barrier
from ._closed_loop import Sample, SimState, draw_noise, init, observation, sample_at, step, vector_field
from ._problem import Params, Structure

SENSOR_CHANNELS = (
    "x_meas",
    "y_meas",
    "psi_meas",
    "r_meas",
    "x_hat",
    "y_hat",
    "psi_hat",
    "u_hat",
    "v_hat",
    "r_hat",
    "x_hat_err",
    "y_hat_err",
    "psi_hat_err",
    "u_hat_err",
    "v_hat_err",
    "r_hat_err",
    "e_hat",
)
"""The sensors' channels (``usvjax.model.sensors``): the GNSS (``x_meas``, ``y_meas``), compass
(``psi_meas``) and gyro (``r_meas``) outputs at t_k; what the controller is shown over the step
(``*_hat``: the measurement or the observer's estimate); its errors ``*_hat_err`` = shown - true
(``psi_hat_err`` wrapped to [-pi, pi]) and ``e_hat``, the position error's norm [m]. Without
``[sensors]`` the controller is shown the true state: the outputs are the truth and the errors 0."""

ENGINE_CHANNELS = (
    "t",
    "x",
    "y",
    "psi",
    "u",
    "v",
    "r",
    "xd",
    "yd",
    "psi_d",
    "xe",
    "ye",
    "e",
    "psi_e",
    "tau_u",
    "tau_r",
    "tau_w1",
    "tau_w2",
    "tau_w3",
    "V",
    "tau_u_applied",
    "tau_r_applied",
    "n1",
    "n2",
    "saturated",
    *SENSOR_CHANNELS,
)
"""Channels every run can record: time, plant state, reference, eq. (2)'s errors, commands,
disturbance, and ``V`` (the controller's Lyapunov candidate, if it declares one); ``tau_u``,
``tau_r`` are what the controller commands, ``tau_u_applied``, ``tau_r_applied`` what the plant
receives (after ``[actuator]`` and, with ``[thrusters]``, what the propellers deliver); ``n1``,
``n2`` the shaft speeds of the port and starboard propellers and ``saturated`` (1/0) the allocation's
saturation indicator (``usvjax.model.thrusters``), NaN without ``[thrusters]``."""


def channels_of(controller: AbstractController | type[AbstractController]) -> tuple[str, ...]:
    """Every channel a run of ``controller`` (object or class) can record: ``ENGINE_CHANNELS`` and
    its declared ``channels``."""
    return ENGINE_CHANNELS + tuple(c for c in controller.channels if c not in ENGINE_CHANNELS)


CHANNELS = (
    "t",
    "x",
    "y",
    "psi",
    "u",
    "v",
    "r",
    "xd",
    "yd",
    "psi_d",
    "xe",
    "ye",
    "e",
    "psi_e",
    "ud",
    "ue",
    "theta_e",
    "rd",
    "re",
    "s1",
    "s2",
    "tau_u",
    "tau_r",
    "delta_hat1",
    "delta_hat2",
    "delta_hat3",
    "tau_w1",
    "tau_w2",
    "tau_w3",
    "V",
    "delta1",
    "delta2",
    "delta3",
    "tau_u_applied",
    "tau_r_applied",
    "n1",
    "n2",
    "saturated",
    *SENSOR_CHANNELS,
)
"""Channels of a run of the paper's controller (``channels_of(PaperController())``, in the order
docs/config-reference.md lists them for `record.channels`)."""


ENGINE_COLUMNS = ("diverged", "t_diverged")
"""Result columns the engine adds to every observer's: the divergence flag and its time [s]
(NaN if never)."""


class Observer(Protocol):
    """Accumulates per-trajectory quantities inside the scan (static, hashable).

    ``columns`` names every result, in output order: the keys ``finalize`` returns plus the
    engine's ``ENGINE_COLUMNS``; ``units`` maps each to its unit (``""``: dimensionless).
    """

    columns: tuple[str, ...]
    units: dict[str, str]

    def init(self, structure: Structure, params: Params) -> Any: ...

    def update(self, structure: Structure, params: Params, acc: Any, sample: Sample, valid) -> Any: ...

    def finalize(self, structure: Structure, params: Params, acc: Any, state: SimState) -> dict: ...


@dataclasses.dataclass(frozen=True)
class RecordSpec:
    """Record ``channels`` (names from ``CHANNELS``) every ``every`` steps, plus the final time."""

    channels: tuple[str, ...] = ("t", "x", "y", "xd", "yd", "e", "psi_e", "tau_u", "tau_r")
    every: int = 10


def channel_values(structure: Structure, params: Params, sample: Sample, names) -> dict:
    """Values of recorded channels at one sample (one trajectory)."""
    ctrl = structure.controller
    o, p, c = sample.out, sample.ode.plant, sample.ode.ctrl
    ref = structure.reference(sample.t, sample.t_piece)
    vals = {
        "t": sample.t,
        "x": p.x,
        "y": p.y,
        "psi": p.psi,
        "u": p.u,
        "v": p.v,
        "r": p.r,
        "xd": ref.xd,
        "yd": ref.yd,
        "psi_d": o.psi_d,
        "xe": o.xe,
        "ye": o.ye,
        "e": jnp.sqrt(o.xe**2 + o.ye**2),
        "psi_e": o.psi_e,
        "tau_u": o.tau_u,
        "tau_r": o.tau_r,
        "tau_w1": sample.tau_w[0],
        "tau_w2": sample.tau_w[1],
        "tau_w3": sample.tau_w[2],
        "tau_u_applied": sample.tau_applied[0],
        "tau_r_applied": sample.tau_applied[1],
    }
    if any(n in names for n in ("n1", "n2", "saturated")):
        vals.update(_thruster_channels(structure, params, sample, o.xe))
    if any(n in names for n in SENSOR_CHANNELS):
        vals.update(_sensor_channels(structure, sample))
    for n in ctrl.channels:  # the controller's named outputs and states (NamedTuples)
        if n in getattr(o, "_fields", ()):
            vals[n] = getattr(o, n)
        elif n in getattr(c, "_fields", ()):
            vals[n] = getattr(c, n)
    if "V" in names:  # the controller's candidate, of its own outputs (with [sensors]: as it computed them)
        V = ctrl.lyapunov(params.gains, params.nominal, sample.out_shown if structure.sensors.active else o)
        vals["V"] = jnp.full_like(o.xe, jnp.nan) if V is None else V  # None: no candidate declared
    missing = [n for n in names if n not in vals]
    if missing:  # channels that need the true flow (``derived_channels``)
        seen = sample.seen if structure.sensors.active else None  # with [sensors]: what the controller saw
        ydot, _ = vector_field(
            structure, params, sample.t, sample.t_piece, sample.ode, sample.r_dot_prev, sample.tau_w, sample.env, seen
        )
        pdot, cdot = ydot.plant, ydot.ctrl
        obs = observation(structure, params, sample.t, sample.t_piece, p if seen is None else seen, sample.r_dot_prev)
        vals.update(ctrl.derived_channels(params.gains, obs, c, o, Truth(sample.tau_w, pdot), cdot, missing))
    return {n: vals[n] for n in names}


def _thruster_channels(structure: Structure, params: Params, sample: Sample, like) -> dict:
    """``n1``, ``n2`` [rad/s] and ``saturated`` (1/0) at a sample; NaN without thrusters."""
    if not structure.thrusters.active:
        nan = jnp.full_like(like, jnp.nan)
        return {"n1": nan, "n2": nan, "saturated": nan}
    n = sample.ode.thrusters
    o = sample.out
    sat = thr.saturated(structure.thrusters, params.thrusters, o.tau_u, o.tau_r, n)
    return {"n1": n[0], "n2": n[1], "saturated": jnp.where(sat, 1.0, 0.0).astype(n.dtype)}


def _sensor_channels(structure: Structure, sample: Sample) -> dict:
    """``SENSOR_CHANNELS`` at a sample: the sensor outputs, what the controller was shown and its
    errors (the truth and zeros without ``[sensors]``)."""
    p = sample.ode.plant
    shown = sample.seen if structure.sensors.active else p
    m = sample.meas if structure.sensors.active else p
    meas = (m.x, m.y, m.psi, m.r)
    vals = dict(zip(("x_meas", "y_meas", "psi_meas", "r_meas"), meas))
    for n in ("x", "y", "psi", "u", "v", "r"):
        vals[f"{n}_hat"] = getattr(shown, n)
        vals[f"{n}_hat_err"] = getattr(shown, n) - getattr(p, n)
    vals["psi_hat_err"] = jnp.arctan2(jnp.sin(vals["psi_hat_err"]), jnp.cos(vals["psi_hat_err"]))
    vals["e_hat"] = jnp.sqrt(vals["x_hat_err"] ** 2 + vals["y_hat_err"] ** 2)
    return vals


def _all_finite(tree) -> jnp.ndarray:
    leaves = jax.tree.leaves(tree)
    ok = jnp.ones((), bool)
    for leaf in leaves:
        ok = ok & jnp.all(jnp.isfinite(leaf))
    return ok


def _sample_ok(params: Params, sample: Sample, alive):
    e = jnp.sqrt(sample.out.xe**2 + sample.out.ye**2)
    return (
        alive
        & jnp.isfinite(e)
        & (e <= params.divergence_bound)
        & jnp.isfinite(sample.out.tau_u)
        & jnp.isfinite(sample.out.tau_r)
    )


def _trajectory_step(structure: Structure, observer: Observer, params: Params, state: SimState, acc, k, noise):
    alive = ~state.diverged
    new, sample = step(structure, params, state, k, noise)
    new = fusion_barrier(new, sample.t)  # materialise the step once, not once per check
    sample_ok = _sample_ok(params, sample, alive)
    ok = fusion_barrier(sample_ok & _all_finite(new.ode), sample.t)
    t_next = sample.t + structure.dt
    t_div = jnp.where(alive & ~ok, jnp.where(sample_ok, t_next, sample.t), state.t_diverged)
    kept = jax.tree.map(lambda a, b: jnp.where(ok, a, b), new, state)
    kept = kept._replace(diverged=~ok, t_diverged=t_div)
    acc = observer.update(structure, params, acc, sample, sample_ok)
    return kept, acc


def _final(structure: Structure, observer: Observer, params: Params, state: SimState, acc, k):
    """The final sample at t_N of one trajectory (after step ``k`` = N): its divergence check, the
    observer's last ``update`` and ``finalize``. Returns ``(results, state)``, ``results`` with the
    ``ENGINE_COLUMNS``. Shared by ``simulate`` and the fused engine (``usvjax.fused``)."""
    alive = ~state.diverged
    smp = sample_at(structure, params, state, k)
    ok = _sample_ok(params, smp, alive)
    state = state._replace(diverged=state.diverged | ~ok, t_diverged=jnp.where(alive & ~ok, smp.t, state.t_diverged))
    acc = observer.update(structure, params, acc, smp, ok)
    res = observer.finalize(structure, params, acc, state)
    res["diverged"] = state.diverged
    res["t_diverged"] = state.t_diverged
    return res, state


@functools.partial(jax.jit, static_argnames=("structure", "observer", "record", "remat", "shared"))
def simulate(
    structure: Structure,
    params: Params,
    observer: Observer,
    record: RecordSpec | None = None,
    remat: bool = False,
    shared: tuple[bool, ...] | None = None,
):
    """Simulate a batch (``params`` leaves have a leading axis B).

    Returns ``(results, records)``: ``results`` maps names to ``(B,)`` arrays (the observer's
    statistics plus ``diverged``, ``t_diverged``); ``records`` maps channel names to
    ``(B, n_records)`` arrays (NaN after divergence), or is ``None`` without ``record``.

    ``remat`` (static, for reverse-mode differentiation): each block of ``noise_block`` steps is
    a ``jax.checkpoint``, so the backward pass stores only the carry at block boundaries
    (``n_steps / noise_block`` carries) and recomputes one block at a time: memory is
    O(B (n_steps / noise_block + noise_block)) instead of O(B n_steps). The default (False)
    traces exactly the program it always did.

    ``shared`` (static; one flag per leaf of ``params``, ``jax.tree.leaves`` order): the flagged
    leaves hold ONE row's value (no batch axis): the batch shares it, and the program computes what
    depends on them alone once, not once per row (``usvjax.batch`` passes the leaves
    ``shared_unbatched`` allows, which give every row's numbers bit for bit).
    """
    n = structure.n_steps
    pax = 0 if shared is None else jax.tree.unflatten(jax.tree.structure(params), [None if f else 0 for f in shared])
    state = jax.vmap(lambda p: init(structure, p), in_axes=(pax,))(params)
    acc = jax.vmap(lambda p: observer.init(structure, p), in_axes=(pax,))(params)
    batched_step = jax.vmap(functools.partial(_trajectory_step, structure, observer), in_axes=(pax, 0, 0, None, 0))
    batched_noise = jax.vmap(functools.partial(draw_noise, structure), in_axes=(pax, None))

    def one_step(carry, noise_k):
        k, st, ac = carry
        st, ac = batched_step(params, st, ac, k, noise_k)
        return (k + 1, st, ac), None

    def noise_block(carry, length):
        # the random numbers of `length` steps for the whole batch, drawn at once (B, L, 3)
        ks = carry[0] + jnp.arange(length, dtype=jnp.int32)
        noise = jnp.swapaxes(batched_noise(params, ks), 0, 1)
        return jax.lax.scan(one_step, carry, noise)[0]

    steps_block = jax.checkpoint(noise_block, static_argnums=(1,)) if remat else noise_block

    def run_steps(carry, length: int):
        K = max(1, min(structure.noise_block, length))
        q, rem = divmod(length, K)
        if q:
            carry = jax.lax.scan(lambda c, _: (steps_block(c, K), None), carry, None, length=q)[0]
        if rem:
            carry = steps_block(carry, rem)
        return carry

    def record_now(st, k):
        def one(p, s):
            smp = sample_at(structure, p, s, k)
            vals = channel_values(structure, p, smp, record.channels)
            return {c: jnp.where(s.diverged, jnp.nan, v) for c, v in vals.items()}

        return jax.vmap(one, in_axes=(pax, 0))(params, st)

    k0 = jnp.zeros((), jnp.int32)
    if record is None:
        k, state, acc = run_steps((k0, state, acc), n)
        recs: Any = None  # else the scan's {channel: (n_blocks, B)} samples
    else:
        every = max(1, min(record.every, n))
        n_blocks, rem = divmod(n, every)

        def block(carry, _):
            rec = record_now(carry[1], carry[0])
            return run_steps(carry, every), rec

        (k, state, acc), recs = jax.lax.scan(block, (k0, state, acc), None, length=n_blocks)
        if rem:
            k, state, acc = run_steps((k, state, acc), rem)

    results, state = jax.vmap(lambda p, st, ac: _final(structure, observer, p, st, ac, k), in_axes=(pax, 0, 0))(
        params, state, acc
    )
    if record is not None:
        last = record_now(state, k)
        recs = {c: jnp.concatenate([recs[c].T, last[c][:, None]], axis=1) for c in record.channels}
    return results, recs
