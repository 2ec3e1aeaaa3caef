"""The package boundary.

* ``hsv_gym_agents`` (the ``agents/`` folder) does not import ``hsv_gym.cli`` (which
  imports it: a cycle); JSON conversion comes from ``hsv_gym.jsonutil``;
* the distribution installs the ``agents/`` folder as ``hsv_gym_agents`` and no
  top-level ``agents``, so another distribution's ``agents`` (e.g. the OpenAI Agents
  SDK) neither shadows hsv_gym's code nor is shadowed by it, also when Python runs in the
  repository root (where the ``agents/`` folder itself is on ``sys.path``).
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _run(code: str, *, cwd: Path, pythonpath: Path | None = None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    if pythonpath is not None:
        env["PYTHONPATH"] = str(pythonpath)
    return subprocess.run([sys.executable, "-c", code], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)


@pytest.fixture()
def other_agents(tmp_path) -> Path:
    """A stand-in for another distribution's top-level ``agents`` package."""
    pkg = tmp_path / "site" / "agents"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text('MARKER = "other distribution"\n')
    (pkg / "sdk.py").write_text("VALUE = 42\n")
    return tmp_path / "site"


@pytest.fixture()
def poisoned_agents(tmp_path) -> Path:
    """An ``agents`` that fails on import: proves hsv_gym never imports a module of that name."""
    pkg = tmp_path / "poison" / "agents"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text('raise RuntimeError("hsv_gym imported a foreign agents")\n')
    return tmp_path / "poison"


def test_agents_does_not_import_the_cli():
    """No module of the agents folder imports hsv_gym.cli (hsv_gym.cli imports them)."""
    for path in sorted((ROOT / "agents").glob("*.py")):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            for n in names:
                assert not n.startswith("hsv_gym.cli"), f"{path.name} imports {n}"


def test_report_json_without_the_cli():
    r = _run("import sys, numpy as np; import hsv_gym_agents.report as rp; "
             "assert rp._jsonable({'a': np.float64(1.5), 'b': float('nan')}) == "
             "{'a': 1.5, 'b': None}; "
             "assert 'hsv_gym.cli' not in sys.modules, 'report imported the CLI'",
             cwd=Path("/"))
    assert r.returncode == 0, r.stderr


def test_installed_as_hsv_gym_agents_not_agents(tmp_path):
    """The wheel holds hsv_gym_agents (with its YAMLs) and no top-level agents."""
    import shutil

    src = tmp_path / "src"  # a copy: setuptools writes build/ into the source tree
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    for name in ("hsv_gym", "agents", "envs_config"):
        shutil.copytree(ROOT / name, src / name, ignore=ignore)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    out = tmp_path / "wheel"
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps",
                        "--no-build-isolation", "-q", "-w", str(out), str(src)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    (whl,) = out.glob("hsv_gym-*.whl")
    names = zipfile.ZipFile(whl).namelist()
    tops = {n.split("/")[0] for n in names if "/" in n and ".dist-info" not in n
            and ".data" not in n.split("/")[0]}
    assert tops == {"hsv_gym", "hsv_gym_agents"}, tops
    for f in ("hsv_gym_agents/__init__.py", "hsv_gym_agents/train.py",
              "hsv_gym_agents/baselines.py", "hsv_gym_agents/hyperparams/ppo.yml",
              "hsv_gym_agents/hyperparams/sac.yml"):
        assert f in names, f
    for p in (ROOT / "agents" / "pretrained").glob("*/*"):  # the shipped policies
        assert f"hsv_gym_agents/pretrained/{p.parent.name}/{p.name}" in names, p
    top_level = [n for n in names if n.endswith(".dist-info/top_level.txt")]
    if top_level:
        assert "agents" not in zipfile.ZipFile(whl).read(top_level[0]).decode().split()


def test_every_package_folder_is_listed():
    """pyproject's explicit package list (needed for the rename) misses no folder."""
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
                 ["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts)
             for p in ROOT.glob("hsv_gym/**/__init__.py")}
    found.add("hsv_gym_agents")
    assert found == listed, found ^ listed


@pytest.mark.parametrize("cwd", ["root", "elsewhere"])
def test_another_agents_is_not_shadowed(cwd, other_agents, tmp_path):
    """With another distribution's agents installed, ``import agents`` gets that one, even
    in the repository root, while hsv_gym_agents keeps working beside it."""
    r = _run("import agents, agents.sdk, hsv_gym_agents.train, hsv_gym_agents.baselines; "
             "assert agents.MARKER == 'other distribution', agents.__file__; "
             "assert agents.sdk.VALUE == 42; "
             "assert hsv_gym_agents.train.__name__ == 'hsv_gym_agents.train'; "
             "print(agents.__file__)",
             cwd=ROOT if cwd == "root" else tmp_path, pythonpath=other_agents)
    assert r.returncode == 0, r.stderr
    assert str(other_agents) in r.stdout


@pytest.mark.parametrize("cwd", ["root", "elsewhere"])
def test_hsv_gym_never_imports_a_module_named_agents(cwd, poisoned_agents, tmp_path):
    """A foreign agents first on sys.path cannot shadow hsv_gym's: the CLI, training,
    evaluation and baselines import hsv_gym_agents only."""
    r = _run("import sys; "
             "import hsv_gym_agents.train, hsv_gym_agents.evaluate, hsv_gym_agents.report, "
             "hsv_gym_agents.baselines, hsv_gym_agents.scenarios; "
             "from hsv_gym.cli import main; "
             "import hsv_gym.cli.train, hsv_gym.cli.evaluate, hsv_gym.cli.demo; "
             "assert 'agents' not in sys.modules",
             cwd=ROOT if cwd == "root" else tmp_path, pythonpath=poisoned_agents)
    assert r.returncode == 0, r.stderr


def test_agents_folder_alone_points_to_hsv_gym_agents():
    """In the repository root with no other agents installed, ``import agents`` fails
    with a message naming the installed name (it is never a second copy of ours)."""
    r = _run("import agents", cwd=ROOT)
    assert r.returncode != 0
    assert "hsv_gym_agents" in r.stderr and "ImportError" in r.stderr


# --------------------------------------------------------------------------------------- locks
def _lock(name: str) -> dict[str, tuple[str, set[str], int]]:
    """requirements/<name>.lock as {normalised name: (version, extras, number of hashes)}."""
    import re

    from packaging.utils import canonicalize_name

    out: dict[str, tuple[str, set[str], int]] = {}
    current = None
    for line in (ROOT / "requirements" / f"{name}.lock").read_text().splitlines():
        m = re.match(r"^([A-Za-z0-9_.\-]+)(\[[^\]]*\])?==([^ \\]+)", line)
        if m:
            extras = set(m.group(2)[1:-1].split(",")) if m.group(2) else set()
            current = canonicalize_name(m.group(1))
            assert current not in out, f"{name}.lock pins {current} twice"
            out[current] = (m.group(3), extras, 0)
        elif current and line.strip().startswith("--hash=sha256:"):
            v, e, n = out[current]
            out[current] = (v, e, n + 1)
        elif line and not line.startswith((" ", "#")):
            raise AssertionError(f"{name}.lock: unexpected line {line!r}")
    return out


def _requirements(*extras: str) -> list:
    from packaging.requirements import Requirement

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    reqs = [Requirement(r) for r in project["dependencies"]]
    for e in extras:
        reqs += [Requirement(r) for r in project["optional-dependencies"][e]]
    return reqs


@pytest.mark.parametrize("lock, extras", [("dev", ("dev",)), ("ray", ("ray", "test"))])
def test_locks_satisfy_pyproject_and_carry_hashes(lock, extras):
    """Every requirement of pyproject.toml (runtime + the lock's extras) is pinned by the
    lock to a version inside its range, with the extras it asks for; every pin carries a
    sha256 hash; torch is left to the torch-first step (requirements/torch.txt). Fails
    after an edit of pyproject.toml that was not followed by `bash scripts/lock.sh`."""
    from packaging.utils import canonicalize_name

    pins = _lock(lock)
    assert all(n >= 1 for _, _, n in pins.values()), [k for k, (_, _, n) in pins.items()
                                                        if n == 0]
    for req in _requirements(*extras):
        name = canonicalize_name(req.name)
        if name == "torch":
            assert name not in pins
            torch_pin = (ROOT / "requirements" / "torch.txt").read_text().split()[-1]
            assert req.specifier.contains(torch_pin.split("==")[1]), (req, torch_pin)
            continue
        assert name in pins, f"{lock}.lock lacks {req}"
        version, got_extras, _ = pins[name]
        assert req.specifier.contains(version, prereleases=True), (lock, str(req), version)
        assert set(req.extras) <= got_extras, (lock, str(req), got_extras)
    # the build requirements of the editable install (no build isolation) are locked too
    build = tomllib.loads((ROOT / "pyproject.toml").read_text())["build-system"]["requires"]
    from packaging.requirements import Requirement

    for r in map(Requirement, build):
        assert r.specifier.contains(pins[canonicalize_name(r.name)][0]), (lock, str(r))


def test_dev_lock_has_the_users_gymnasium_and_no_ray():
    """The dev/CI environment tests the Gymnasium a plain `pip install hsv_gym` resolves
    (the newest 1.x), not RLlib's pin; Ray lives in its own lock."""
    from packaging.version import Version

    dev, ray = _lock("dev"), _lock("ray")
    assert "ray" not in dev and "ray" in ray
    assert Version(dev["gymnasium"][0]) > Version(ray["gymnasium"][0])
    shared = {k for k in dev if k in ray and k not in ("gymnasium",)}
    # the two environments agree on everything else they share, so the Ray step tests
    # the same numpy, SB3, ... as the main run
    differ = {k: (dev[k][0], ray[k][0]) for k in shared if dev[k][0] != ray[k][0]}
    assert not {k for k in differ if k in ("numpy", "scipy", "stable-baselines3", "numba",
                                           "pydantic")}, differ
    assert "pip" in _lock("pip")
