"""Data parallelism: a batch sharded over 2 host devices gives the same rows, bit for bit."""

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from conftest import run

from usvjax import config as cfg
from usvjax.batch import trajectory_keys

pytestmark = pytest.mark.slow  # a second process with 2 host devices

SCRIPT = textwrap.dedent(
    """
    import json, sys
    import jax, numpy as np
    import usvjax
    from usvjax import config as cfg
    from usvjax.batch import prepare, run, trajectory_keys
    from usvjax.metrics import Statistics
    usvjax.runtime.configure()  # float64 and the fusion settings of every usvjax process (this one: 2 devices)
    assert len(jax.devices()) == 2, jax.devices()
    r = cfg.resolve({"simulation": {"duration": 8.0}})
    st = cfg.build_structure(r.values)
    keys = trajectory_keys(5, np.arange(7))
    vals = dict(r.values)
    vals["controller.k1"] = np.linspace(0.05, 0.2, 7)
    vals["plant.m11_scale"] = np.linspace(0.8, 1.2, 7)
    p = cfg.build_params(vals, keys)
    placed, _ = prepare(p, np.float64)
    assert len(placed.key.sharding.device_set) == 2   # the default path really shards
    two, _ = run(st, p, Statistics())                               # padded to 8, 4 rows per device
    one, _ = run(st, p, Statistics(), devices=jax.devices()[:1])    # the same on one device
    from usvjax.batch import unbatched_leaves
    from usvjax.simulate import shared_leaves
    assert unbatched_leaves(st, p, Statistics(), None, shared_leaves(p))  # some leaves go unbatched ...
    shared, _ = run(st, p, Statistics(), shared=shared_leaves(p))  # ... replicated on both devices
    json.dump({"two": {k: np.asarray(v).tolist() for k, v in two.items()},
               "one": {k: np.asarray(v).tolist() for k, v in one.items()},
               "shared": {k: np.asarray(v).tolist() for k, v in shared.items()}}, sys.stdout)
    """
)


def test_two_host_devices_equal_one_device_bit_for_bit():
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=2", JAX_PLATFORMS="cpu")
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    res = json.loads(out.stdout)
    # this (single-device) process computes the same batch
    r = cfg.resolve({"simulation": {"duration": 8.0}})
    keys = trajectory_keys(5, np.arange(7))
    vals = dict(r.values)
    vals["controller.k1"] = np.linspace(0.05, 0.2, 7)
    vals["plant.m11_scale"] = np.linspace(0.8, 1.2, 7)
    here, _ = run(cfg.build_structure(r.values), cfg.build_params(vals, keys))
    assert len(np.unique(here["e_rms"])) == 7  # seven genuinely different rows
    for c, v in here.items():
        a = np.asarray(v, dtype=float)
        np.testing.assert_array_equal(np.asarray(res["two"][c], dtype=float), a, err_msg=f"2 devices: {c}")
        np.testing.assert_array_equal(np.asarray(res["one"][c], dtype=float), a, err_msg=f"1 device: {c}")
        np.testing.assert_array_equal(np.asarray(res["shared"][c], dtype=float), a, err_msg=f"shared leaves: {c}")
