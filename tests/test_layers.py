"""The layer contract of pyproject.toml ([tool.importlinter]) holds: import-linter's
``lint-imports`` over hsv_gym and hsv_gym_agents (docs/development/index.md, "Layers")."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _lint_imports() -> str:
    exe = Path(sys.executable).with_name("lint-imports")
    if exe.is_file():
        return str(exe)
    found = shutil.which("lint-imports")
    assert found is not None, ("lint-imports not found: import-linter is part of the dev "
                               "extra (requirements/dev.lock), which the test command installs")
    return found


def test_layer_contract_is_kept():
    proc = subprocess.run([_lint_imports(), "--no-cache"], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, f"lint-imports failed:\n{proc.stdout}\n{proc.stderr}"
    assert "0 broken" in proc.stdout
