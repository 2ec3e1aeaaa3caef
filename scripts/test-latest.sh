#!/usr/bin/env bash
# The test suite on the newest releases the ranges in pyproject.toml allow, not the locks:
# the scheduled check that the locks are not hiding a break a user of `pip install
# hsv_gym` would hit (a new mypy, numpy, Gymnasium or SB3 release).
#
#   bash scripts/test-latest.sh          # same arguments as scripts/test.sh
#
# Environments .venv-latest (the dev extra) and .venv-latest-ray (the ray and test
# extras), upgraded to the newest allowed releases on every run (pip --upgrade
# --upgrade-strategy eager; torch too, to the newest release the range allows: on this
# machine's pip that is the 2.14.1 build on its disk, a CUDA build of ~5.5 GB). It prints
# the resolved versions of the main dependencies first, so a failure can be matched to
# the release that caused it; then the same pytest, mypy and Ray steps as scripts/test.sh. Run it on a schedule (e.g. weekly) and before `bash scripts/lock.sh`;
# CI's `.ci/run` uses the locks.
set -euo pipefail
# shellcheck source=scripts/test.sh
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/test.sh"

hsv_gym_latest_versions() {
    python - <<'PY'
from importlib import metadata
names = ["numpy", "scipy", "gymnasium", "stable-baselines3", "torch", "numba", "pydantic",
         "matplotlib", "scikit-learn", "mypy", "pytest", "ruff", "mkdocs-material", "ray"]
for n in names:
    try:
        print(f"[hsv_gym latest] {n:<18} {metadata.version(n)}")
    except metadata.PackageNotFoundError:
        pass
PY
}

hsv_gym_setup latest
hsv_gym_latest_versions
deactivate
hsv_gym_test latest "$@"
