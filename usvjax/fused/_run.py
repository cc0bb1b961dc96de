"""``run``: a batch through the fused engine (same arguments and outputs as ``usvjax.batch.run``).

The engine's own functions are traced for ONE trajectory (``jax.make_jaxpr``, params and state
as flat leaves): one step of ``simulate``'s scan (the step's noise drawn by ``draw_noise`` for
that step alone: row k depends on (key, k) only, so it equals the block draw of the XLA engine),
the divergence check and the observer's ``update``; the final sample and ``finalize``.
``_translate`` turns them into scalar source, ``_kernel`` compiles it with the time loop inside.
The state at t = 0 (``init`` with the observer's ``init``) is computed by XLA, once per row
(``jax.vmap`` of the same function, the XLA engine's numbers), and read by the kernel as further
per-row inputs: it runs once and holds the largest straight-line code (the sea's gust
harmonics: 32 Threefry blocks and 64 sin/cos per trajectory), which the kernel need not compile.
Nothing of the model, controller or statistics is written here.
"""

from __future__ import annotations

import dataclasses
import functools
import os
import sys
import time
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from ..simulate import (
    Observer,
    Params,
    RecordSpec,
    Structure,
    batch_size,
    cast_params,
    draw_noise,
    final_sample,
    init,
    shared_leaves,
    trajectory_step,
)
from ._kernel import generate, layout, load
from ._translate import Unsupported

WIDTH = 32
"""Lanes of a block in the generated code (a multiple of the SIMD width: 8 float64 per AVX-512
register); one thread steps a block through the whole time loop. On the bench problem, B = 4000
x 150 s, idle 2-core EPYC, LLVM's default vector width: 16 lanes 36.5 M trajectory-steps/s,
32 lanes 65.4; with 512-bit vectors 42.8, 60.5 and 64 lanes 49.4; 32 lanes again at B = 8000:
55.5-60.7 (256-bit) and 54.5-55.1 (512-bit) (docs/explanation/fused-engine.md, "Speed").
The lanes of a block run the same code whatever L: results do not depend on it, bit for bit."""
DEFAULT_LANES = WIDTH
"""Trajectories per block (at most ``WIDTH``: the remaining lanes repeat the block's last one)."""


@dataclasses.dataclass(frozen=True)
class Options:
    """``lanes``: trajectories per block (1 .. ``WIDTH``); ``threads``: Numba threads (None:
    Numba's default, one per core); ``fast_trig`` (default): sin, cos and atan2 by the
    branch-free polynomials of ``_trig`` and log by that of ``_log`` (<= 1 ulp each; vectorised
    by LLVM) instead of libm (scalar
    calls, which keep the lane loop from vectorising: about 3x slower). With the polynomials the
    statistics are XLA's to the last bits of each call, carried by the closed loop (6.6e-15 to
    4.8e-10 relative on converged rows of the named studies); with libm they are XLA's bit for bit
    where XLA calls libm too (docs/explanation/fused-engine.md, "Agreement over the named studies")."""

    lanes: int = DEFAULT_LANES
    threads: int | None = None
    fast_trig: bool = True

    @classmethod
    def from_env(cls) -> Options:
        """The options of ``usvjax.batch.run``'s fused path: ``USVJAX_FUSED_FAST_TRIG=0`` (libm),
        ``USVJAX_FUSED_LANES``, ``USVJAX_FUSED_THREADS`` (the defaults where unset)."""
        env = os.environ
        threads = env.get("USVJAX_FUSED_THREADS")
        return cls(
            lanes=int(env.get("USVJAX_FUSED_LANES", DEFAULT_LANES)),
            threads=int(threads) if threads else None,
            fast_trig=env.get("USVJAX_FUSED_FAST_TRIG", "1") != "0",
        )


def _one(params: Params):
    """One trajectory's leaves (ShapeDtypeStructs) of a batch ``params``."""
    return jax.tree.map(lambda x: jax.ShapeDtypeStruct(np.shape(x)[1:], np.asarray(x).dtype), params)


def _functions(structure: Structure, observer: Observer, ptree):
    """The three per-trajectory functions, on flat leaf lists."""
    pdef = jax.tree.structure(ptree)

    def unflat_p(leaves):
        return jax.tree.unflatten(pdef, leaves)

    p_example = jax.tree.map(lambda s: jnp.zeros(s.shape, s.dtype), ptree)
    carry0 = jax.eval_shape(lambda p: (init(structure, p), observer.init(structure, p)), p_example)
    cdef = jax.tree.structure(carry0)

    def f_init(*pl):
        p = unflat_p(list(pl))
        return jax.tree.leaves((init(structure, p), observer.init(structure, p)))

    def f_step(*args):
        n_p = pdef.num_leaves
        p = unflat_p(list(args[:n_p]))
        st, acc = jax.tree.unflatten(cdef, list(args[n_p:-1]))
        k = args[-1]
        noise = draw_noise(structure, p, jnp.reshape(k, (1,)))[0]
        st, acc = trajectory_step(structure, observer, p, st, acc, k, noise)
        return jax.tree.leaves((st, acc))

    def f_final(*args):  # simulate's final sample and finalize, for one trajectory
        n_p = pdef.num_leaves
        p = unflat_p(list(args[:n_p]))
        st, ac = jax.tree.unflatten(cdef, list(args[n_p:-1]))
        k = args[-1]
        res, _ = final_sample(structure, observer, p, st, ac, k)
        return [res[c] for c in observer.columns]

    return f_init, f_step, f_final, carry0


def _dce(closed):
    """``closed`` without the equations no output needs (e.g. psi_e at the RK4 stages 2-4)."""
    from jax.extend.core import ClosedJaxpr

    try:
        from jax._src.interpreters import partial_eval as pe
    except ImportError:  # pragma: no cover - a jax without it: translate everything
        return closed
    jaxpr, _ = pe.dce_jaxpr(closed.jaxpr, [True] * len(closed.jaxpr.outvars), instantiate=True)
    return ClosedJaxpr(jaxpr, closed.consts)


@dataclasses.dataclass
class Program:
    """A compiled fused program: the kernel, the column layouts and what it was built from."""

    kernel: Any
    init: Any
    """``init(*params_leaves)``: the carry's leaves at t = 0 for every row (XLA, jitted)."""
    pcols: list
    ucols: list
    shared: tuple[bool, ...] | None
    rcols: list
    npf: int
    npi: int
    nuf: int
    nui: int
    nrf: int
    nri: int
    out_dtypes: list
    primitives: frozenset
    build_s: float


@functools.lru_cache(maxsize=32)
def _program(structure: Structure, observer: Observer, ptree_key, fast_trig: bool, shared) -> Program:
    t0 = time.perf_counter()
    ptree = ptree_key.tree
    f_init, f_step, f_final, carry0 = _functions(structure, observer, ptree)
    pl = jax.tree.leaves(ptree)
    cl = jax.tree.leaves(carry0)
    k = jax.ShapeDtypeStruct((), jnp.int32)
    n_p, n_c = len(pl), len(cl)
    # the kernel's inputs: the params' leaves, then the carry at t = 0 (from XLA, ``init`` below),
    # which its init copies into the state; step and final ignore those extra inputs
    ji = _dce(jax.make_jaxpr(lambda *a: list(a[n_p:]))(*pl, *cl))
    js = _dce(jax.make_jaxpr(lambda *a: f_step(*a[:n_p], *a[n_p + n_c :]))(*pl, *cl, *cl, k))
    jf = _dce(jax.make_jaxpr(lambda *a: f_final(*a[:n_p], *a[n_p + n_c :]))(*pl, *cl, *cl, k))
    outs = [v.aval for v in jf.jaxpr.outvars]
    flags = (shared if shared is not None else (False,) * n_p) + (False,) * n_c
    pcols, npf, npi = layout([a for a, f in zip(pl + cl, flags, strict=True) if not f])
    ucols, nuf, nui = layout([a for a, f in zip(pl + cl, flags, strict=True) if f])
    ccols, ncf, nci = layout(cl)
    rcols, nrf, nri = layout(outs)
    for a in list(pl) + list(cl) + outs:
        if np.dtype(a.dtype) not in (np.float64,) and not (
            np.issubdtype(a.dtype, np.integer) or np.dtype(a.dtype) == np.bool_
        ):
            raise Unsupported(f"dtype {a.dtype}")
    src = generate(ji, js, jf, pcols, ccols, rcols, (npf, npi, ncf, nci), WIDTH, fast_trig, ucols=ucols, shared=flags)
    try:
        import numba  # noqa: F401
    except ImportError:
        raise Unsupported("numba is not installed") from None
    mod = load(src.text)
    return Program(
        mod.kernel,
        jax.jit(jax.vmap(f_init)),
        pcols,
        ucols,
        shared,
        rcols,
        npf,
        npi,
        nuf,
        nui,
        nrf,
        nri,
        [a.dtype for a in outs],
        src.primitives,
        time.perf_counter() - t0,
    )


@dataclasses.dataclass(frozen=True)
class _TreeKey:
    """Hashable key of a one-trajectory params tree (structure, shapes, dtypes)."""

    tree: object

    def _sig(self):
        leaves, d = jax.tree.flatten(self.tree)
        return (str(d), tuple((tuple(s.shape), str(s.dtype)) for s in leaves))

    def __hash__(self):
        return hash(self._sig())

    def __eq__(self, other):
        return isinstance(other, _TreeKey) and self._sig() == other._sig()


def program(structure: Structure, observer: Observer, params: Params, fast_trig: bool = False, shared=None) -> Program:
    """The compiled program for a batch ``params`` (cast already) whose ``shared`` leaves (one
    flag per leaf, ``usvjax.simulate.shared_leaves``; None: none) are equal in every row;
    raises ``Unsupported``."""
    if structure.jnp_dtype != jnp.float64:
        raise Unsupported(f"dtype {structure.dtype}")
    return _program(structure, observer, _TreeKey(_one(params)), fast_trig, shared)  # type: ignore[arg-type]  # observers are frozen dataclasses


def _pack(cols, leaves, nf, ni, B):
    PF = np.empty((nf, B), np.float64)
    PI = np.zeros((ni, B), np.int64)
    for c, x in zip(cols, leaves, strict=True):
        a = np.asarray(x).reshape(B, c.size)
        dst = PF if c.array == "F" else PI
        dst[c.start : c.start + c.size] = a.T
    return PF, PI


def run_fused(
    structure: Structure, params: Params, observer: Observer, options: Options = Options()
) -> dict[str, np.ndarray]:
    """The statistics ``{column: (B,)}`` of a batch through the fused engine (``Unsupported``: it
    cannot run this program)."""
    params = cast_params(params, structure.jnp_dtype)
    params = jax.tree.map(np.asarray, params)
    prog = program(structure, observer, params, options.fast_trig, shared_leaves(params))
    B = batch_size(params)
    leaves = jax.tree.leaves(params)
    flags = prog.shared if prog.shared is not None else (False,) * len(leaves)
    carry0 = [np.asarray(x) for x in prog.init(*leaves)]  # the state at t = 0, by XLA
    PF, PI = _pack(prog.pcols, [x for x, f in zip(leaves, flags, strict=True) if not f] + carry0, prog.npf, prog.npi, B)
    UF, UI = _pack(prog.ucols, [x[:1] for x, f in zip(leaves, flags, strict=True) if f], prog.nuf, prog.nui, 1)
    RF = np.empty((prog.nrf, B), np.float64)
    RI = np.zeros((prog.nri, B), np.int64)
    import numba

    old = numba.get_num_threads()
    want = options.threads or old
    numba.set_num_threads(min(want, numba.config.NUMBA_NUM_THREADS))
    try:
        prog.kernel(
            PF, PI, UF.reshape(-1), UI.reshape(-1), RF, RI, B, structure.n_steps, min(WIDTH, max(1, int(options.lanes)))
        )
    finally:
        numba.set_num_threads(old)
    out = {}
    for name, c, dt in zip(observer.columns, prog.rcols, prog.out_dtypes, strict=True):
        a = (RF if c.array == "F" else RI)[c.start : c.start + c.size].T.reshape((B, *c.shape))
        out[name] = a.astype(dt)
    return out


def run(
    structure: Structure,
    params: Params,
    observer: Observer,
    record: RecordSpec | None = None,
    options: Options | None = None,
) -> tuple[dict[str, np.ndarray], None]:
    """``usvjax.batch.run``'s outputs from the fused engine; raises ``Unsupported`` for what it
    cannot run (recording, float32, a primitive without a rule). ``options`` None:
    ``Options.from_env()``."""
    if record is not None:
        raise Unsupported("recording (record)")
    return run_fused(structure, params, observer, Options.from_env() if options is None else options), None


def fallback_line(reason: Unsupported) -> str:
    """The one line printed when a run falls back to the XLA engine."""
    return f"usvjax: the fused engine cannot run this program ({reason}); running it on xla"


def report_fallback(reason: Unsupported) -> None:
    if os.environ.get("USVJAX_FUSED_QUIET") != "1":
        print(fallback_line(reason), file=sys.stderr, flush=True)
