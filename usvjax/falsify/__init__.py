"""Worst-case search through the differentiable simulator (``usvjax falsify``): the
``[falsify]`` section, the search space, the objectives, the three searches and their outputs;
``run`` is the whole workflow (resumable per search, see ``_run``).

Needs the optional extra ``falsify`` (optax for ``gradient``, cma for ``cmaes``), imported only
when a search runs."""

from ._figures import disturbance_figure, progress_figure, trajectory_figure
from ._methods import SEARCHES, MissingExtra, Trace, require
from ._objectives import OBJECTIVES, TAU_DIVERGED, ObjectiveParams, Objectives, score, smooth_column
from ._output import Worst, confirm, frame, to_toml, worst_config, worst_of
from ._problem import Problem, candidate_values, evaluate_values, make_problem, objective_params
from ._progress import SearchProgress
from ._run import SEARCH_DIR, STATE, FalsifyRun, run, search_file, search_key
from ._section import METHODS, SECTION, FalsifySettings, defaults, parse_section
from ._space import THETA_MAX, SearchSpace, space_of

__all__ = [
    "METHODS",
    "OBJECTIVES",
    "SEARCHES",
    "SEARCH_DIR",
    "SECTION",
    "STATE",
    "TAU_DIVERGED",
    "THETA_MAX",
    "FalsifyRun",
    "FalsifySettings",
    "MissingExtra",
    "ObjectiveParams",
    "Objectives",
    "Problem",
    "SearchProgress",
    "SearchSpace",
    "Trace",
    "Worst",
    "candidate_values",
    "confirm",
    "defaults",
    "disturbance_figure",
    "evaluate_values",
    "frame",
    "make_problem",
    "objective_params",
    "parse_section",
    "progress_figure",
    "require",
    "run",
    "score",
    "search_file",
    "search_key",
    "smooth_column",
    "space_of",
    "to_toml",
    "trajectory_figure",
    "worst_config",
    "worst_of",
]
