"""Worker process: ``python -m benchmarks._worker SPEC.json OUT.json`` (see ``_measure.run_spec``).

Each worker is a fresh process, so its resident-memory figures are its own.
"""

from __future__ import annotations

import json
import os
import sys


def main(argv: list[str]) -> int:
    spec_path, out_path = argv
    with open(spec_path) as f:
        spec = json.load(f)
    if spec.get("impl") == "diffrax":
        os.environ.setdefault("EQX_ON_ERROR", "nan")
    from usvjax.runtime import configure, enable_float64

    # the process set-up of the CLI: one host device per core
    if spec.get("impl") in ("usvjax", "usvjax-env", "usvjax-fused", "usvjax-fused-env"):
        os.environ.setdefault("USVJAX_CACHE_DIR", "off")  # compile times are measured
        configure()
    else:  # the baselines are float64 too (diffrax through jax)
        enable_float64()
    from ._measure import run_spec

    result = run_spec(spec)
    with open(out_path, "w") as f:
        json.dump(result, f)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
