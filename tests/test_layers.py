"""The layer contract of pyproject.toml ([tool.importlinter]) holds: import-linter's
``lint-imports`` over hsv_gym and hsv_gym_agents (docs/development/index.md, "Layers")."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _lint_imports() -> str:
    exe = Path(sys.executable).with_name("lint-imports")
    if exe.is_file():
        return str(exe)
    found = shutil.which("lint-imports")
    if found is None:
        pytest.skip("import-linter is not installed (the dev extra installs it)")
    return found


def test_layer_contract_is_kept():
    pytest.importorskip("importlinter", reason="import-linter is not installed (dev extra)")
    proc = subprocess.run([_lint_imports(), "--no-cache"], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, f"lint-imports failed:\n{proc.stdout}\n{proc.stderr}"
    assert "0 broken" in proc.stdout
