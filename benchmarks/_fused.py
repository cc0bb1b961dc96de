"""The fused engine's row (``usvjax-fused``): usvjax's own closed loop, params and observer
(``_usvjax``: ``TrackingError``, e_final and e_rms, as the ``usvjax`` row), run by
``usvjax.fused`` (``simulation.engine = "fused"``): the engine's jaxpr of one trajectory
translated into one Numba kernel with the time loop inside, blocks of ``LANES`` trajectories over
the cores. Its noise is the engine's own Threefry draw, bit for bit (``tests/test_fused.py``).

``USVJAX_FUSED_LANES`` (default ``usvjax.fused.DEFAULT_LANES``) and ``USVJAX_FUSED_FAST_TRIG=0``
(libm's sin/cos/atan2 instead of the default polynomials) choose the kernel; "compile s" is the
trace, translation and Numba compile (or its on-disk cache load) of the first call.
"""

from __future__ import annotations

from ._problem import BenchProblem
from ._usvjax import params as usvjax_params
from ._usvjax import structure as usvjax_structure

NAME = "usvjax-fused"


def available() -> str | None:
    try:
        import numba  # noqa: F401
    except ImportError:
        return "numba is not installed (pip install numba)"
    return None


def options():
    from usvjax.fused import Options

    return Options.from_env()


def compile(problem: BenchProblem, dtype: str = "float64", full: bool = False, env: bool = False):  # noqa: A001
    """Trace, translate and compile the kernel (a first run on the batch); returns
    ``(run, params, B)``: ``run(params)`` gives ``(results, None)`` like the XLA executable."""
    import jax
    import numpy as np

    from usvjax.fused import run_fused
    from usvjax.metrics import Statistics, TrackingError

    observer = Statistics() if full else TrackingError()
    structure = usvjax_structure(problem, dtype, env)
    params = usvjax_params(problem, env)
    opts = options()
    small = jax.tree.map(lambda a: np.asarray(a)[:2], params)  # compile on a small batch (same program)
    run_fused(structure, small, observer, opts)

    def run(p):
        return run_fused(structure, p, observer, opts), None

    return run, params, problem.batch
