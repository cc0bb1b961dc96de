"""Controllers: the protocol every controller follows, the paper's PI sliding-mode +
backstepping adaptive controller (eqs. (2)-(39)), the built-in baselines (``backstepping``; ``los``:
LOS guidance + speed assignment + PID heading autopilot; ``smc``: a classical sliding-mode
controller) and the registry by ``controller.kind``."""

from ._backstepping import BacksteppingController, BacksteppingGains, BacksteppingOutputs
from ._gains import Gains
from ._laws import (
    ControllerState,
    Derivatives,
    Outputs,
    derivatives_along,
    evaluate,
    init_state,
    rates,
    true_deltas,
    wrap_angle,
)
from ._los import LosController, LosGains, LosOutputs, LosState
from ._options import CHOICES, ControllerOptions
from ._paper import PaperController
from ._paper_lyapunov import identity_terms, lyapunov_v6, paper_rhs
from ._protocol import (
    DEBUG_ENV,
    REQUIRED_OUTPUTS,
    Controller,
    ControllerError,
    Tracking,
    Truth,
    call_controller,
    check_controller,
    check_outputs,
    check_state,
    controller_label,
    has_lyapunov,
    tracking,
)
from ._registry import CONTROLLERS, controller_class, register
from ._smc import SlidingModeController, SmcGains, SmcOutputs, SmcState

__all__ = [
    "CHOICES",
    "BacksteppingController",
    "BacksteppingGains",
    "BacksteppingOutputs",
    "CONTROLLERS",
    "DEBUG_ENV",
    "REQUIRED_OUTPUTS",
    "Controller",
    "ControllerError",
    "ControllerOptions",
    "ControllerState",
    "Derivatives",
    "Gains",
    "LosController",
    "LosGains",
    "LosOutputs",
    "LosState",
    "Outputs",
    "PaperController",
    "SlidingModeController",
    "SmcGains",
    "SmcOutputs",
    "SmcState",
    "Tracking",
    "Truth",
    "call_controller",
    "check_controller",
    "check_outputs",
    "check_state",
    "controller_class",
    "controller_label",
    "derivatives_along",
    "evaluate",
    "has_lyapunov",
    "identity_terms",
    "init_state",
    "lyapunov_v6",
    "paper_rhs",
    "rates",
    "register",
    "tracking",
    "true_deltas",
    "wrap_angle",
]
