"""The generated kernel: source from three translated jaxprs, compiled by Numba, cached.

Layout (structure of arrays): every per-trajectory leaf of shape S is ``prod(S)`` columns; float
columns are rows of one float64 array, integer and boolean ones rows of one int64 array
(``PF``/``PI`` the params, ``RF``/``RI`` the results). The carry (simulation state and the
observer's accumulator) of a block of L trajectories lives in the block's own ``(columns, L)``
arrays, in cache for the whole time loop::

    for each block of L trajectories (prange: one block per thread at a time):
        init every lane
        for k in 0 .. N-1:
            uniform part of step k (time, reference: once for the block)
            for each lane: step k (closed loop, noise, divergence check, observer update)
        uniform part of the final sample; for each lane: final sample and finalize

A lane's arithmetic does not depend on L, its block or the thread running it: results are the
same bit for bit for every block size and thread count.

The source is written to ``<cache>/fused/k_<hash>.py`` and compiled with ``cache=True``: a second
process with the same program loads the machine code from Numba's on-disk cache.
"""

from __future__ import annotations

import hashlib
import importlib.util
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._translate import Emitter, Val, _kind

VERSION = "2"  # bump when the generated code changes meaning (part of the source hash)


@dataclass(frozen=True)
class Column:
    """Where the components of one leaf live: ``array`` ("F" float, "I" int/bool), first row."""

    array: str
    start: int
    size: int
    shape: tuple[int, ...]
    dtype: np.dtype


def layout(avals) -> tuple[list[Column], int, int]:
    """Columns of leaves ``avals`` (shape, dtype): (columns, n float rows, n int rows)."""
    cols, nf, ni = [], 0, 0
    for a in avals:
        n = int(np.prod(a.shape)) if a.shape else 1
        if _kind(a.dtype) == "f":
            cols.append(Column("F", nf, n, tuple(a.shape), np.dtype(a.dtype)))
            nf += n
        else:
            cols.append(Column("I", ni, n, tuple(a.shape), np.dtype(a.dtype)))
            ni += n
    return cols, nf, ni


def _loads(cols: list[Column], load, prefix: str, uniform=False):
    """(lines, Vals): local names loading each column; ``load(array, row)`` is the source of one
    element ("F"/"I", row index), an int64 for "I"."""
    lines, vals = [], []
    for li, c in enumerate(cols):
        names = []
        for j in range(c.size):
            nm = f"{prefix}{li}_{j}"
            src = load(c.array, c.start + j)
            if _kind(c.dtype) == "b":
                src = f"({src} != 0)"
            lines.append(f"{nm} = {src}")
            names.append(nm)
        vals.append(Val(names, c.shape, c.dtype, uniform))
    return lines, vals


def _stores(cols: list[Column], vals: list[Val], store):
    """Statements storing each column; ``store(array, row, expr)`` (an int64 expr for "I")."""
    lines = []
    for c, v in zip(cols, vals, strict=True):
        comps = v.comps if len(v.comps) == c.size else v.comps * c.size
        for j, e in enumerate(comps):
            if _kind(c.dtype) == "b":
                e = f"(1 if {e} else 0)"
            elif _kind(c.dtype) == "f" and _kind(v.dtype) != "f":
                e = f"float({e})"
            lines.append(store(c.array, c.start + j, e))
    return lines


def _indent(lines, n):
    pad = "    " * n
    return [pad + ln for ln in lines]


@dataclass
class Source:
    text: str
    primitives: frozenset


def generate(
    init_jaxpr,
    step_jaxpr,
    final_jaxpr,
    pcols,
    ccols,
    rcols,
    counts,
    width: int = 16,
    fast_trig: bool = False,
    ucols=(),
    shared: tuple[bool, ...] | None = None,
) -> Source:
    """The kernel module's source. ``*_jaxpr``: ClosedJaxprs of one trajectory, with flat inputs
    (params) -> carry, (params, carry, k) -> carry, (params, carry, k) -> results. ``counts``:
    (float, int) rows of params and carry. ``shared`` (one flag per params leaf; None: none): the
    flagged leaves are the same for every trajectory of the batch, laid out in ``ucols`` (the
    others in ``pcols``), read once per block from ``UF``/``UI`` and *uniform*: what depends on
    them alone is computed once per step for the block, not once per lane.

    A block is ``width`` lanes (a constant of the generated code) in ONE float64 buffer: row r of
    lane j at ``r * width + j`` (integer rows hold the int64 bit pattern), params rows first, then
    the carry's. Every lane loop has the constant trip count ``width`` and touches one base
    pointer at constant offsets, so LLVM can vectorise it without run-time alias checks. A block
    holds ``lanes <= width`` trajectories (a run-time argument); the lanes past them repeat the
    block's last trajectory and are not stored."""
    npf, npi, ncf, nci = counts
    W = width
    P_I, C_F, C_I = npf, npf + npi, npf + npi + ncf  # first buffer row of each part
    rows = npf + npi + ncf + nci
    prims: set[str] = set()

    def param_load(a, r):
        return f"BUF[{r * W} + j]" if a == "F" else f"_f64_as_i64(BUF[{(P_I + r) * W} + j])"

    def carry_load(a, r):
        return f"BUF[{(C_F + r) * W} + j]" if a == "F" else f"_f64_as_i64(BUF[{(C_I + r) * W} + j])"

    def carry_store(a, r, e):
        return f"BUF[{(C_F + r) * W} + j] = {e}" if a == "F" else f"BUF[{(C_I + r) * W} + j] = _i64_as_f64({e})"

    def result_store(a, r, e):
        return f"{'RF' if a == 'F' else 'RI'}[{r}, lo + j] = {e}"

    e0 = Emitter(hoist=False, fast_trig=fast_trig, prefix="a")
    ld_p, bv = _loads(pcols, param_load, "p")
    ld_u, uv = _loads(list(ucols), lambda a, r: f"U{a}[{r}]", "u", uniform=True)
    flags = shared if shared is not None else (False,) * (len(bv) + len(uv))
    it_b, it_u = iter(bv), iter(uv)
    pv = [next(it_u) if f else next(it_b) for f in flags]
    out0 = e0.closed(init_jaxpr, pv)
    prims |= e0.primitives

    e1 = Emitter(hoist=True, fast_trig=fast_trig, prefix="s")
    ld_c, cv = _loads(ccols, carry_load, "c")
    kval = Val(["k"], (), np.dtype(np.int32), True)
    out1 = e1.closed(step_jaxpr, pv + cv + [kval])
    prims |= e1.primitives

    e2 = Emitter(hoist=True, fast_trig=fast_trig, prefix="f")
    out2 = e2.closed(final_jaxpr, pv + cv + [kval])
    prims |= e2.primitives

    L: list[str] = [
        '"""Generated by usvjax.fused (do not edit): one program of the fused engine."""',
        f"# helpers {helpers_hash()}",
        "import math",
        "import numpy as np",
        "import numba as nb",
        "from usvjax.fused._helpers import (_NAN, _INF, _fmax, _fmin, _fsign, _round_away, _idiv, _irem, _f2i,",
        "    _srl64, _u64_to_f, _i64_as_f64, _f64_as_i64, _threefry2x32, _psincos, _patan2, _plog, _sqrt)",
        "",
        f"WIDTH = {W}",
        "",
        "",
        "@nb.njit(cache=True, error_model='numpy', nogil=True)",
        "def block(PF, PI, UF, UI, RF, RI, lo, hi, n_steps):",
        "    n = hi - lo",
        *_indent(ld_u, 1),
        f"    BUF = np.empty({max(rows, 1) * W}, np.float64)",
        f"    for j in range({W}):",
        "        src = lo + min(j, n - 1)",
        f"        for r in range({npf}):",
        f"            BUF[r * {W} + j] = PF[r, src]",
        f"        for r in range({npi}):",
        f"            BUF[({P_I} + r) * {W} + j] = _i64_as_f64(PI[r, src])",
        f"    for j in range({W}):",
    ]
    L += _indent(ld_p, 2) + _indent(e0.body, 2) + _indent(_stores(ccols, out0, carry_store), 2)
    L += ["    for k in range(n_steps):"]
    L += _indent(e1.pre, 2)
    L += [f"        for j in range({W}):"]
    L += _indent(ld_p + ld_c, 3) + _indent(e1.body, 3) + _indent(_stores(ccols, out1, carry_store), 3)
    L += ["    k = n_steps"]
    L += _indent(e2.pre, 1)
    L += ["    for j in range(n):"]
    L += _indent(ld_p + ld_c, 2) + _indent(e2.body, 2) + _indent(_stores(rcols, out2, result_store), 2)
    L += [
        "",
        "",
        "@nb.njit(cache=True, parallel=True)",
        "def kernel(PF, PI, UF, UI, RF, RI, B, n_steps, lanes):",
        "    n_blocks = (B + lanes - 1) // lanes",
        "    for b in nb.prange(n_blocks):",
        "        lo = b * lanes",
        "        block(PF, PI, UF, UI, RF, RI, lo, min(lo + lanes, B), n_steps)",
        "",
    ]
    return Source("\n".join(L), frozenset(prims))


def helpers_hash() -> str:
    """Hash of the helper modules the generated code calls: Numba's on-disk cache of a module
    does not follow its imports, so a change of a helper must change the generated source."""
    here = Path(__file__).parent
    h = hashlib.sha256(VERSION.encode())
    for name in ("_helpers.py", "_trig.py", "_log.py", "_bits.py"):
        h.update((here / name).read_bytes())
    return h.hexdigest()[:16]


_LOADED: dict[str, object] = {}


def cache_folder() -> Path:
    """Where generated modules (and Numba's cache of them) live: beside usvjax's compile cache."""
    from ..runtime import cache_dir

    c = cache_dir()
    base = c.parent / "fused" if c is not None else Path(tempfile.gettempdir()) / "usvjax-fused"
    base.mkdir(parents=True, exist_ok=True)
    return base


def load(source: str):
    """The compiled module of ``source`` (written once per source hash; imported once per process)."""
    h = hashlib.sha256((VERSION + source).encode()).hexdigest()[:20]
    mod = _LOADED.get(h)
    if mod is not None:
        return mod
    path = cache_folder() / f"k_{h}.py"
    if not path.exists() or path.read_text() != source:
        tmp = path.with_suffix(f".{id(source)}.tmp")
        tmp.write_text(source)
        tmp.replace(path)
    name = f"usvjax_fused_k_{h}"
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    _LOADED[h] = mod
    return mod
