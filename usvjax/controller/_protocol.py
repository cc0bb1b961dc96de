"""What a controller is to the engine: static options, traced params, and three pure functions.

A controller (the paper's, a published baseline, or a user's own class) is a frozen dataclass
(hashable: it is part of the compiled ``Structure``; a new option value compiles a new variant)
with

* ``Params``: a ``NamedTuple`` of traced numbers (gains), each field declared with
  ``usvjax.fields.spec`` (default, range, unit, doc): they become the keys of its config section
  and are swept without recompiling;
* ``init(params, model, reference, t, t_piece, plant) -> state``: its own state (a pytree of
  scalars per trajectory, possibly empty ``()``) at the start;
* ``evaluate(params, model, reference, t, t_piece, plant, state, r_dot_prev, barrier=None) ->
  out``: the commanded ``tau_u`` [N] and ``tau_r`` [N m] and its named outputs (a ``NamedTuple``;
  it must have the fields of ``REQUIRED_OUTPUTS``: the tracking errors of eq. (2) as
  ``tracking`` computes them, and the commands);
* ``rates(params, model, reference, t, t_piece, plant, state, r_dot_prev, out, truth=None) ->
  d(state)/dt``, integrated with the plant by the same RK4 (``timing = "continuous"``) or by
  forward Euler with tau held over the step (``"zoh"``).

It sees the measured plant state, the reference (a pure function of time with exact
derivatives) and its own nominal ``model`` (``VesselParams``), never the true plant or the
disturbance: ``truth`` (the true disturbance and plant derivative) is passed only to a controller
that sets ``uses_truth = True``, an explicitly marked oracle (the paper's ``surface = "oracle"``).
``r_dot_prev`` is the backward difference of r over the previous step (measured).

Optional, for ``check-lyapunov`` and the V columns of the statistics: ``lyapunov(params, model,
out) -> V``, ``lyapunov_bound(params, model, out)`` (the claimed upper bound on dV/dt, e.g. the
right-hand side of (38)) and ``gain_condition(params, model) -> bool`` (the claim's conditions
on the gains); ``lyapunov_labels`` (a dict with keys ``V``, ``bound``, ``condition``) names them in
the ``check-lyapunov`` summary (default: the paper's V6*, (38), k3 m11 >= 1, k5 m33 >= 1).
"""

from __future__ import annotations

import os
import sys
import traceback
from typing import Any, ClassVar, NamedTuple, Protocol, runtime_checkable

import jax
import jax.numpy as jnp

from ..errors import UsageError
from ..model import PlantState
from ..reference import Reference, RefPoint

REQUIRED_OUTPUTS = ("xe", "ye", "psi_e", "psi_d", "tau_u", "tau_r")
"""Fields every controller output has: eq. (2)'s errors [m, m, rad], psi_d [rad], the commands."""


class Truth(NamedTuple):
    """What only an oracle controller is shown: the true disturbance (3,) held over the step and
    the true plant derivative."""

    tau_w: Any
    plant_dot: PlantState


@runtime_checkable
class Controller(Protocol):
    """The controller protocol (see the module docstring)."""

    name: ClassVar[str]
    Params: ClassVar[type]
    uses_truth: bool
    timing: str
    psi_d: str

    def init(self, params, model, reference: Reference, t, t_piece, plant: PlantState) -> Any: ...

    def evaluate(self, params, model, reference: Reference, t, t_piece, plant: PlantState, state, r_dot_prev,
                 barrier=None) -> Any: ...

    def rates(self, params, model, reference: Reference, t, t_piece, plant: PlantState, state, r_dot_prev, out,
              truth: Truth | None = None) -> Any: ...


class Tracking(NamedTuple):
    """The reference and the tracking errors of eq. (2)-(4) at one time (scalars per trajectory).

    ref: the reference point; F [m/s] its speed (4); psi_d [rad] (3); psi_d_dot [rad/s];
    F_dot [m/s^2]; cos_psi, sin_psi of the vessel's heading; xe, ye [m] (2) in the body frame;
    sin_psi_e, cos_psi_e of psi_e = psi - psi_d and psi_e [rad] itself wrapped to (-pi, pi].
    """

    ref: RefPoint
    F: Any
    psi_d: Any
    psi_d_dot: Any
    F_dot: Any
    cos_psi: Any
    sin_psi: Any
    xe: Any
    ye: Any
    sin_psi_e: Any
    cos_psi_e: Any
    psi_e: Any


def tracking(reference: Reference, t, t_piece, plant: PlantState, psi_d: str = "atan2", barrier=None) -> Tracking:
    """Eq. (2)-(4) from the measured state and the reference, the way the paper's controller forms
    them (``psi_d = "atan2"``: four-quadrant (3); ``"arctan"``: the literal arctan). sin/cos(psi_e)
    come from sin/cos(psi) and of psi_d by the angle-difference identities (psi_d depends on t
    only). ``barrier`` (identity by default) separates the phases for XLA, as in the engine."""
    bar = barrier or (lambda x: x)
    ref = reference(t, t_piece)
    F = jnp.sqrt(ref.xd_dot**2 + ref.yd_dot**2)  # (4)
    if psi_d == "atan2":
        psi_d_ = jnp.arctan2(ref.yd_dot, ref.xd_dot)  # (3), four-quadrant
    else:
        psi_d_ = jnp.arctan(ref.yd_dot / ref.xd_dot)  # (3), literal
    psi_d_dot = (ref.xd_dot * ref.yd_ddot - ref.yd_dot * ref.xd_ddot) / (F * F)
    F_dot = (ref.xd_dot * ref.xd_ddot + ref.yd_dot * ref.yd_ddot) / F

    c, s = bar((jnp.cos(plant.psi), jnp.sin(plant.psi)))
    dx, dy = plant.x - ref.xd, plant.y - ref.yd
    xe = c * dx + s * dy  # (2)
    ye = -s * dx + c * dy  # (2)
    cd, sd = jnp.cos(psi_d_), jnp.sin(psi_d_)
    se = s * cd - c * sd
    ce = c * cd + s * sd
    psi_e = jnp.arctan2(se, ce)
    c, s, xe, ye, se, ce = bar((c, s, xe, ye, se, ce))
    return Tracking(ref, F, psi_d_, psi_d_dot, F_dot, c, s, xe, ye, se, ce, psi_e)


def has_lyapunov(controller) -> bool:
    """Whether ``controller`` declares a Lyapunov candidate (``lyapunov``)."""
    return callable(getattr(controller, "lyapunov", None))


def check_controller(controller) -> str | None:
    """None if ``controller`` looks like a controller (see ``Controller``), else what is missing."""
    missing = [n for n in ("init", "evaluate", "rates") if not callable(getattr(controller, n, None))]
    missing += [n for n in ("name", "Params") if not hasattr(controller, n)]
    if missing:
        return f"missing {', '.join(missing)}"
    if getattr(controller, "timing", "continuous") not in ("continuous", "zoh"):
        return f"timing must be 'continuous' or 'zoh', got {controller.timing!r}"
    if not (isinstance(controller.Params, type) and hasattr(controller.Params, "_fields")):
        return "Params must be a NamedTuple of traced numbers"
    return None


DEBUG_ENV = "USVJAX_DEBUG"
"""``USVJAX_DEBUG=1``: a user's controller's exception propagates with its full traceback instead
of the one-line ``ControllerError``."""


class ControllerError(UsageError):
    """A user's controller raised, or returned outputs of the wrong shape (one line naming the
    controller, the method and the output)."""


def controller_label(controller) -> str:
    """``'module:ClassName'`` of a controller (object or class): what ``controller.kind`` names."""
    cls = controller if isinstance(controller, type) else type(controller)
    return f"{cls.__module__}:{cls.__qualname__}"


def _is_builtin(controller) -> bool:
    cls = controller if isinstance(controller, type) else type(controller)
    return cls.__module__.split(".")[0] == "usvjax"


def _where(exc: BaseException, controller) -> str:
    """`` at file.py:line`` of the innermost frame of the traceback in the controller's module."""
    cls = controller if isinstance(controller, type) else type(controller)
    module = getattr(sys.modules.get(cls.__module__), "__file__", None)
    frames = [f for f in traceback.extract_tb(exc.__traceback__) if module and f.filename == module]
    return f" at {os.path.basename(frames[-1].filename)}:{frames[-1].lineno}" if frames else ""


def call_controller(controller, method: str, *args, **kwargs):
    """``controller.method(*args, **kwargs)``. An exception in a user's controller (any class outside
    usvjax) becomes a one-line ``ControllerError`` naming the controller, the method and the exception,
    unless ``USVJAX_DEBUG=1``; a built-in controller's exception propagates unchanged (a bug of usvjax)."""
    fn = getattr(controller, method)
    if _is_builtin(controller) or os.environ.get(DEBUG_ENV, "") not in ("", "0"):
        return fn(*args, **kwargs)
    try:
        return fn(*args, **kwargs)
    except UsageError:
        raise
    except Exception as exc:  # noqa: BLE001 - the user's code: one line naming it
        first = (str(exc).strip().splitlines() or [""])[0]
        raise ControllerError(
            f"controller '{controller_label(controller)}': {method}() raised {type(exc).__name__}"
            f"{': ' + first if first else ''}{_where(exc, controller)} (set {DEBUG_ENV}=1 for the full traceback)"
        ) from None


def _shape(x) -> tuple:
    return tuple(getattr(x, "shape", ()))


def check_outputs(controller, out, like) -> None:
    """``evaluate``'s output must be a NamedTuple with every ``REQUIRED_OUTPUTS`` field; those and the
    declared ``channels`` among its fields (what the engine integrates with and records) must hold one
    value per trajectory (the shape of ``like``, a plant state entry). Raises ``ControllerError``."""
    if _is_builtin(controller):
        return
    who = f"controller '{controller_label(controller)}': evaluate()"
    fields = getattr(out, "_fields", None)
    if fields is None:
        raise ControllerError(f"{who} returned a {type(out).__name__}, expected a NamedTuple with the fields "
                              f"{list(REQUIRED_OUTPUTS)} (and its own)")
    missing = [n for n in REQUIRED_OUTPUTS if n not in fields]
    if missing:
        raise ControllerError(f"{who} output has no {missing} (required: {list(REQUIRED_OUTPUTS)})")
    want = _shape(like)
    for name in [n for n in fields if n in REQUIRED_OUTPUTS or n in getattr(controller, "channels", ())]:
        got = _shape(getattr(out, name))
        if got != want:
            raise ControllerError(f"{who} output '{name}' has shape {got}, expected {want} (one value per "
                                  "trajectory, like the plant state it is given)")


def check_state(controller, method: str, got, like) -> None:
    """``init`` (``like``: a plant state entry) or ``rates`` (``like``: the controller's state) must
    return the controller's state: the same tree, one value per trajectory per entry."""
    if _is_builtin(controller):
        return
    who = f"controller '{controller_label(controller)}': {method}()"
    if method == "init":
        for path, leaf in jax.tree_util.tree_leaves_with_path(got):
            if _shape(leaf) != _shape(like):
                raise ControllerError(f"{who} state entry {jax.tree_util.keystr(path) or 'state'} has shape "
                                      f"{_shape(leaf)}, expected {_shape(like)} (one value per trajectory)")
        return
    want, have = jax.tree.structure(like), jax.tree.structure(got)
    if want != have:  # type: ignore[operator]  # PyTreeDef compares by structure
        raise ControllerError(f"{who} returned {have}, expected d(state)/dt of the same structure as init()'s "
                              f"state {want}")
    for (path, a), b in zip(jax.tree_util.tree_leaves_with_path(got), jax.tree.leaves(like)):
        if _shape(a) != _shape(b):
            raise ControllerError(f"{who} entry {jax.tree_util.keystr(path)} has shape {_shape(a)}, expected "
                                  f"{_shape(b)} (that of the state entry)")
