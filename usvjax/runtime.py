"""Process set-up, done once by whoever owns the process (the CLI, a worker, a test session).

Importing usvjax changes nothing global. ``configure()`` does, before JAX's backend starts:

* float64: ``jax_enable_x64`` on (usvjax's default dtype; ``float64=False`` leaves it as JAX has it);
* host devices: ``--xla_force_host_platform_device_count`` = ``USVJAX_HOST_DEVICES`` (default
  ``auto`` = one per core), so a CPU batch is sharded over every core (``XLA_FLAGS`` naming the
  count wins);
* compile cache: the persistent compilation cache in ``USVJAX_CACHE_DIR`` (default
  ``~/.cache/usvjax/jax``; ``off`` disables it), so a second run of a variant loads its program;
* fusion: ``USVJAX_XLA_FUSION`` = ``multi-output`` (default) adds XLA:CPU's multi-output fusion
  (``--xla_backend_extra_options=xla_cpu_use_multi_output_fusion``), its small-while-loop
  hoisting for every loop (``SMALL_WHILE``: the time loop compiled as one kernel) and, on x86-64,
  code without FMA (``--xla_cpu_max_isa=AVX``) to ``XLA_FLAGS``. XLA then fuses without duplicating shared
  work (``fusion_barrier`` is then the identity): the step is
  ~1.6x faster on a CPU. Without FMA every multiply and add is rounded on its own, so a number
  does not depend on how XLA groups operations into kernels, which multi-output fusion does
  differently for different batch shapes (with FMA contraction, batch size and device count
  would change last bits). ``xla`` leaves XLA's default fusion and ISA (the ``fusion_barrier``
  conditionals then keep XLA from duplicating shared work). The two differ in the last bits:
  ``studies/benchmark/README.md``, "Multi-output fusion".

A float64 run in a process where float64 is off fails with ``Float64Unavailable`` (see
``require_dtype``) instead of silently running in float32.
"""

from __future__ import annotations

import os
import platform
from pathlib import Path

from .errors import UsageError

HOST_DEVICES_ENV = "USVJAX_HOST_DEVICES"
CACHE_ENV = "USVJAX_CACHE_DIR"
DEFAULT_CACHE = Path.home() / ".cache" / "usvjax" / "jax"
FUSION_ENV = "USVJAX_XLA_FUSION"
FUSION_MODES = ("multi-output", "xla")
DEFAULT_FUSION = "multi-output"
MULTI_OUTPUT_FUSION = "xla_cpu_use_multi_output_fusion"
"""The XLA:CPU backend option (an entry of ``--xla_backend_extra_options``) that turns on
multi-output fusion and turns off duplicating producers into several fusions."""
SMALL_WHILE = "xla_cpu_small_while_loop_byte_threshold=1000000000"
"""The XLA:CPU backend option that hoists every while loop whose buffers are under the threshold
(bytes; XLA's default 1024) into one function, which the thunk emitter compiles as a single
kernel instead of a series of thunks (``xla/service/cpu/small_while_loop_hoisting_pass.h``):
the engine's time loop then runs without the per-iteration thunk dispatch. The same numbers bit
for bit; on the bench problem (B = 10 000 x 600 s, idle, runs alternated with XLA's default
threshold) 1.0-1.2x (``studies/benchmark/README.md``, "Issue 23")."""
NO_FMA = "--xla_cpu_max_isa=AVX"
"""XLA:CPU's code without FMA instructions (x86-64), so LLVM cannot contract a multiply and an add."""


class RuntimeSetupError(UsageError):
    """A bad runtime setting (environment variable); the message names it."""


class Float64Unavailable(RuntimeError):
    """A float64 computation was asked for in a process whose JAX runs in float32."""


def host_devices(value: str | None = None) -> int:
    """The number of CPU host devices ``USVJAX_HOST_DEVICES`` asks for (``auto``: one per core)."""
    want = os.environ.get(HOST_DEVICES_ENV, "auto") if value is None else value
    if want.strip().lower() == "auto":
        return os.cpu_count() or 1
    try:
        n = int(want)
    except ValueError:
        raise RuntimeSetupError(f"{HOST_DEVICES_ENV} must be a positive integer or 'auto', got {want!r}") from None
    if n < 1:
        raise RuntimeSetupError(f"{HOST_DEVICES_ENV} must be a positive integer or 'auto', got {want!r}")
    return n


def cache_dir() -> Path | None:
    """The persistent compilation cache folder (None: disabled)."""
    c = os.environ.get(CACHE_ENV, str(DEFAULT_CACHE))
    return None if c.strip().lower() == "off" else Path(c)


def fusion_mode(value: str | None = None) -> str:
    """The fusion ``USVJAX_XLA_FUSION`` asks for: ``multi-output`` (default) or ``xla``."""
    want = (os.environ.get(FUSION_ENV, DEFAULT_FUSION) if value is None else value).strip().lower()
    if want not in FUSION_MODES:
        raise RuntimeSetupError(f"{FUSION_ENV} must be one of {', '.join(FUSION_MODES)}, got {want!r}")
    return want


def with_multi_output_fusion(flags: str) -> str:
    """``flags`` (an ``XLA_FLAGS`` value) with ``MULTI_OUTPUT_FUSION`` and ``SMALL_WHILE`` among
    its backend extra options (added to an ``--xla_backend_extra_options`` already there, else as
    a new flag; an option the flags name already is kept as given) and, on x86-64, ``NO_FMA``
    unless the flags name an ISA already."""
    words = flags.split()
    missing = ",".join(e for e in (MULTI_OUTPUT_FUSION, SMALL_WHILE) if e.split("=")[0] not in flags)
    if missing:
        key = "--xla_backend_extra_options="
        at = [i for i, w in enumerate(words) if w.startswith(key)]
        if at:
            rest = words[at[0]][len(key) :]
            words[at[0]] = f"{key}{missing}" + (f",{rest}" if rest else "")
        else:
            words.append(f"{key}{missing}")
    if "xla_cpu_max_isa" not in flags and platform.machine().lower() in ("x86_64", "amd64"):
        words.append(NO_FMA)
    return " ".join(words)


def multi_output_fusion() -> bool:
    """Whether this process's ``XLA_FLAGS`` turn on XLA:CPU's multi-output fusion (read when the
    engine traces; XLA reads the flags once, when its backend starts)."""
    return MULTI_OUTPUT_FUSION in os.environ.get("XLA_FLAGS", "")


def active_fusion() -> str:
    """The fusion mode this process's engine runs under (``FUSION_MODES``): ``multi-output`` when
    ``XLA_FLAGS`` hold multi-output fusion, else ``xla`` (also for a process never configured)."""
    return "multi-output" if multi_output_fusion() else "xla"


def fusion_barrier(tree, t):
    """Identity that XLA cannot fuse across: a ``lax.cond`` on the (unbatched) time ``t``.

    XLA's CPU loop fusion duplicates every shared intermediate into each consumer's fusion (the
    RK4 step became ~30x the program's trigonometry). ``lax.optimization_barrier`` is removed
    before fusion on CPU; a conditional is not, and under ``vmap`` a cond whose predicate is
    unbatched stays a conditional. Values pass through unchanged (bit for bit). The engine puts
    it between the phases of a step; a controller may put it between its own phases (the paper's
    does, from ``Observation.t``).

    With XLA:CPU's multi-output fusion on (``multi_output_fusion()``, the CLI's default) XLA never
    duplicates a producer, so the barrier is the identity: the step then compiles to ~100
    kernels of ~600 operations per trajectory instead of ~150 of ~620 (``studies/benchmark``).
    """
    if multi_output_fusion():
        return tree
    import jax
    import jax.numpy as jnp

    def same(x):  # a different but equivalent branch, so XLA cannot merge the two away
        return jax.tree.map(lambda a: a * 1 if jnp.issubdtype(a.dtype, jnp.floating) else a, x)

    return jax.lax.cond(t >= 0, lambda x: x, same, tree)


def configure(float64: bool = True) -> None:
    """Set up this process for usvjax (see the module docstring). Settings that need JAX's
    backend not to have started yet (host devices, fusion) only take effect if it has not."""
    flags = os.environ.get("XLA_FLAGS", "")
    if "xla_force_host_platform_device_count" not in flags:
        n = host_devices()
        if n > 1:
            flags = f"{flags} --xla_force_host_platform_device_count={n}".strip()
    if fusion_mode() == "multi-output" and not _backend_started():
        flags = with_multi_output_fusion(flags)
    if flags != os.environ.get("XLA_FLAGS", ""):
        os.environ["XLA_FLAGS"] = flags
    import jax

    if float64:
        jax.config.update("jax_enable_x64", True)
    cache = cache_dir()
    if cache is not None:
        try:
            cache.mkdir(parents=True, exist_ok=True)
            jax.config.update("jax_compilation_cache_dir", str(cache))
            jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
        except (OSError, AttributeError):  # read-only home or an old jax: run without the cache
            pass


def _backend_started() -> bool:
    """Whether JAX's backends have been initialised in this process (XLA_FLAGS are then fixed)."""
    import sys

    xb = sys.modules.get("jax._src.xla_bridge")
    return xb is not None and xb.backends_are_initialized()


def enable_float64() -> None:
    """Switch JAX to 64-bit (``jax_enable_x64``) without touching anything else."""
    import jax

    jax.config.update("jax_enable_x64", True)


def require_dtype(dtype) -> None:
    """Raise ``Float64Unavailable`` if ``dtype`` is float64 and this process's JAX is 32-bit."""
    import jax
    import numpy as np

    if np.dtype(dtype) == np.float64 and not jax.config.jax_enable_x64:  # type: ignore[attr-defined]  # a run-time flag
        raise Float64Unavailable(
            "this run is float64 but JAX's 64-bit mode is off in this process: call "
            "usvjax.runtime.configure() (or jax.config.update('jax_enable_x64', True)) before computing, "
            'or set simulation.dtype = "float32"'
        )
