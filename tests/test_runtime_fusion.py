"""The fusion settings ``usvjax.runtime.configure`` gives a process (``USVJAX_XLA_FUSION``)."""

from __future__ import annotations

import os
import platform

import pytest

from usvjax import runtime
from usvjax.runtime import (
    MULTI_OUTPUT_FUSION,
    NO_FMA,
    SMALL_WHILE,
    RuntimeSetupError,
    fusion_mode,
    with_multi_output_fusion,
)

X86 = platform.machine().lower() in ("x86_64", "amd64")


def test_mode_default_and_values():
    assert fusion_mode("multi-output") == "multi-output"
    assert fusion_mode(" XLA ") == "xla"
    with pytest.raises(RuntimeSetupError, match="USVJAX_XLA_FUSION must be one of multi-output, xla, got 'fast'"):
        fusion_mode("fast")


def test_flags_added_once_and_merged_into_existing_extra_options():
    f = with_multi_output_fusion("--xla_force_host_platform_device_count=2")
    assert f.split()[0] == "--xla_force_host_platform_device_count=2"
    assert f"--xla_backend_extra_options={MULTI_OUTPUT_FUSION},{SMALL_WHILE}" in f.split()
    assert (NO_FMA in f.split()) == X86
    assert with_multi_output_fusion(f) == f  # idempotent
    merged = with_multi_output_fusion("--xla_backend_extra_options=foo=1 --xla_cpu_max_isa=AVX2")
    assert merged.split() == [
        f"--xla_backend_extra_options={MULTI_OUTPUT_FUSION},{SMALL_WHILE},foo=1",
        "--xla_cpu_max_isa=AVX2",
    ]
    # a threshold the user gives is kept
    mine = with_multi_output_fusion("--xla_backend_extra_options=xla_cpu_small_while_loop_byte_threshold=4096")
    assert (
        mine.split()[0]
        == f"--xla_backend_extra_options={MULTI_OUTPUT_FUSION},xla_cpu_small_while_loop_byte_threshold=4096"
    )


def test_this_process_runs_the_default_engine():
    """The test session is configured as the CLI is (conftest): multi-output fusion on, so the
    engine's fusion barriers are the identity (no conditional is traced for them)."""
    assert runtime.multi_output_fusion()
    assert MULTI_OUTPUT_FUSION in os.environ["XLA_FLAGS"]
    import jax
    import jax.numpy as jnp

    from usvjax.simulate import fusion_barrier

    jaxpr = jax.make_jaxpr(lambda x: fusion_barrier(x * 2.0, jnp.float64(1.0)))(jnp.ones(3))
    assert "cond" not in str(jaxpr)


def test_outputs_record_the_mode_and_a_study_resumes_only_under_it(tmp_path):
    from usvjax.config import ConfigError, xla_fusion
    from usvjax.study import build_study, check_directory

    study = build_study({"sweep": {"axes": {"controller.k1": [1.0, 2.0]}}})
    assert xla_fusion() == "multi-output"
    check_directory(tmp_path, study, {"config_hash": study.config_hash, "xla_fusion": "multi-output"})
    check_directory(tmp_path, study, {"config_hash": study.config_hash})  # written before the key existed
    with pytest.raises(ConfigError, match="computed with USVJAX_XLA_FUSION=xla, this process runs multi-output"):
        check_directory(tmp_path, study, {"config_hash": study.config_hash, "xla_fusion": "xla"})
