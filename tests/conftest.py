"""Shared fixtures: an isolated ROM cache per test session and the coarse test ROM."""

from __future__ import annotations

import os
import tempfile
import warnings

import pytest


def pytest_configure(config):  # noqa: ARG001
    # ROM artifacts of the test session go to a private directory (never the user's cache)
    if "HSV_GYM_CACHE" not in os.environ or os.environ.get("HSV_GYM_TEST_KEEP_CACHE") != "1":
        os.environ["HSV_GYM_CACHE"] = tempfile.mkdtemp(prefix="hsv_gym_test_cache_")


@pytest.fixture(scope="session")
def test_cfg():
    from hsv_gym.config import load_config

    return load_config("test")


@pytest.fixture(scope="session")
def test_bundle(test_cfg):
    from hsv_gym.materials import MaterialRangeWarning
    from hsv_gym.rom.bundle import load_or_build

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MaterialRangeWarning)
        return load_or_build(test_cfg, progress=False)


@pytest.fixture(scope="session")
def ray_local(tmp_path_factory):
    """One local Ray instance (2 CPUs) shared by the session's Ray tests, stopped at the end.

    Its workers see ``HSV_GYM_CACHE`` = an empty folder of their own (``worker_cache``),
    not the driver's: what they need must come through the object store, as on a cluster
    without a shared filesystem. Ray's session files go to its default temp folder (never
    the repository); ``RAY_AUTH_MODE`` is not touched."""
    ray = pytest.importorskip("ray")
    worker_cache = tmp_path_factory.mktemp("ray_worker_cache")
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False,
             logging_level="error",
             runtime_env={"env_vars": {"HSV_GYM_CACHE": str(worker_cache)}})
    try:
        yield {"worker_cache": worker_cache}
    finally:
        ray.shutdown()
