"""``configs/current_limit.toml``: every built-in vessel with every built-in controller, over a
current-speed x direction grid that reaches past the speed at which tracking was seen to break
(studies/current_sweep: 0.75 m/s), with seeds so that every speed has a success interval."""

from __future__ import annotations

from pathlib import Path

import pytest

from usvjax import config as cfg
from usvjax.study import build_study

CONFIGS = Path(__file__).resolve().parent.parent / "configs"


def test_current_limit_covers_every_vessel_and_controller():
    study = build_study(cfg.load_toml(CONFIGS / "current_limit.toml"))
    assert study.name == "current_limit"
    pairs = {(v.values["vessel.kind"], v.values["controller.kind"]) for v in study.variants}
    assert pairs == {(a, b) for a in ("paper", "cybership2", "otter") for b in ("paper", "los", "backstepping", "smc")}
    # vessel-specific settings come with the vessel (as in configs/vessels.toml): the controllers'
    # model is that vessel's diagonal approximation, and the Otter brings its thrust limits
    m11 = {v.values["vessel.kind"]: v.values["vessel.m11"] for v in study.variants}
    assert m11["paper"] == 200.0 and len(set(m11.values())) == 3
    tau = {v.values["vessel.kind"]: v.values["actuator.tau_u_max"] for v in study.variants}
    assert tau["otter"] == pytest.approx(2 * 24.4 * 9.81 / 2) and tau["paper"] == float("inf")  # 24.4 kgf each
    axes = {a.key: list(a.values) for a in study.axes}
    assert axes["current.speed"][0] == 0.0 and max(axes["current.speed"]) >= 1.5
    assert sorted(axes["current.direction"]) == [0.0, 90.0, 180.0, 270.0]
    assert study.seeds >= 2  # 4 directions x seeds trajectories per speed and variant
    assert study.resolved.values["current.kind"] == "constant"
    assert study.n_trajectories == 12 * 8 * 4 * study.seeds
