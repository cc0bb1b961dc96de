"""benchmarks/probes: every probe either runs at a tiny size (one subprocess each, as a user runs it:
``PYTHONPATH=. python benchmarks/probes/NAME.py ARGS`` from the checkout root) or is a one-off
measurement script, excluded here with the reason and carrying a header that says what it measured
and when. No timing assertions: the probes' numbers are measurements, only their plumbing is tested."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PROBES = ROOT / "benchmarks" / "probes"

# probe -> (tiny arguments, a text its output contains, the library it needs beyond usvjax's own)
SMOKE: dict[str, tuple[list[str], str, str | None]] = {
    "jax_ceiling.py": (["64", "24"], "fusions in the program", None),
    "jax_kernels.py": (["4", "20", "2"], "dispatch probe on one device", None),
    "jax_step_profile.py": (["4", "polynomial"], "trig=polynomial", None),  # the patched variant only
    "jax_trig.py": (["4096", "1000"], "jnp polynomial: max error", None),
    "jax_levers.py": (["4", "0.1", "1"], "poly, no barriers", None),
    "jax_fusion_modes.py": (["4", "0.1", "1", "multi-output+fma"], "multi-output+fma", None),  # one child
    "sub_batch.py": (["8", "0.1", "1", "none,2"], "B = 8", None),
    "requirements_cost.py": (["8", "0.6", "1", "4"], "bit for bit (8 rows)", None),
    "numba_lanes.py": (["--lanes", "8", "--batch", "8", "--duration", "0.05", "--rounds", "1"], "B = 8", "numba"),
}
# one-off measurement scripts: not smoke-run (the reason), each with a "One-off measurement" header
ONE_OFF = {
    "fusion_accuracy.py": "runs three full `usvjax sweep`s per config in fresh processes (minutes even for a tiny "
    "config); it measured the multi-output engine against the previous one on 2026-12-16, once",
    "fused_agreement.py": "compiles a fused kernel per config and variant (~35-140 s each); it measured the "
    "fused engine against XLA over the named studies on 2026-12-24, once",
    "fused_ablations.py": "a Numba compile of ~35 s per ablation, and its results are wrong by design; it "
    "measured where the fused kernel's time goes on 2026-12-24, once",
    "fused_fission.py": "two Numba compiles of ~35-60 s; it measured the fused kernel with its step's lane loop "
    "split per RK4 stage against the kernel as generated on 2026-12-25, once",
    "noise_draw.py": "three XLA compiles of the bench problem and nothing to check; it measured what the engine's "
    "Threefry draw costs the XLA engine on 2026-12-25, once",
    "sea_parts.py": "the fused kernels of the sea compile for 1-9 minutes each; it measured what each sea "
    "section costs in both engines on 2026-12-25, once",
}


def probe_scripts() -> list[str]:
    """The probes a user runs (``_*.py`` are their shared helpers, imported by them)."""
    return sorted(p.name for p in PROBES.glob("*.py") if not p.name.startswith("_"))


def test_every_probe_is_smoke_run_or_a_documented_one_off():
    scripts = probe_scripts()
    assert scripts, f"no probes under {PROBES}"
    assert set(scripts) == set(SMOKE) | set(ONE_OFF), "a probe is neither smoke-run nor listed as a one-off"
    assert not set(SMOKE) & set(ONE_OFF)
    for name in ONE_OFF:
        header = (PROBES / name).read_text().split('"""')[1]
        assert "One-off measurement" in header and "2026-" in header, f"{name}: no dated one-off header"


@pytest.mark.slow  # a fresh process each (JAX import and compile: ~5-40 s on 2 cores)
@pytest.mark.parametrize("name", sorted(SMOKE))
def test_probe_runs_at_a_tiny_size(name):
    args, expected, needs = SMOKE[name]
    if needs is not None:
        pytest.importorskip(needs)
    env = dict(os.environ, PYTHONPATH=str(ROOT), USVJAX_CACHE_DIR="off")
    proc = subprocess.run(
        [sys.executable, str(PROBES / name), *args], cwd=ROOT, env=env, capture_output=True, text=True, timeout=600
    )
    assert proc.returncode == 0, f"{name} exited {proc.returncode}:\n{proc.stderr[-3000:]}"
    assert expected in proc.stdout, proc.stdout[-2000:]
