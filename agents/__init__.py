"""hsv_gym's agents: SB3 training, evaluation harness, baseline controllers, RL Zoo YAMLs.

Installed name: ``hsv_gym_agents``. The source folder is ``agents/`` at the top of the
repository, but the distribution installs it as ``hsv_gym_agents`` (``package-dir``
mapping in ``pyproject.toml``) and installs no top-level ``agents`` module, so it can
neither shadow nor be shadowed by another distribution's ``agents`` (e.g. the OpenAI
Agents SDK, ``pip install openai-agents``). Import it as::

    from hsv_gym_agents.train import train
    from hsv_gym_agents.baselines import make_baseline

Inside a checkout the folder itself is also on ``sys.path`` whenever the repository root
is (a shell or ``python -m ...`` started there, pytest's rootdir). An ``import agents``
that reaches this file under the name ``agents`` is not ours: it is handed to the next
``agents`` on ``sys.path`` (another distribution's, which is then imported as usual),
or, when there is none, fails with an ``ImportError`` that names ``hsv_gym_agents``.
"""

from __future__ import annotations

import sys
from pathlib import Path

_INSTALLED_NAME = "hsv_gym_agents"


def _defer_top_level_import() -> None:
    """Replace this module in ``sys.modules["agents"]`` by the next ``agents`` found on
    ``sys.path`` outside this checkout; ``ImportError`` if there is none."""
    import importlib.machinery
    import importlib.util

    here = Path(__file__).resolve().parent.parent
    others = []
    for entry in sys.path:
        try:
            resolved = Path(entry or ".").resolve()
        except (OSError, RuntimeError):  # pragma: no cover - unreadable path entry
            continue
        if resolved != here:
            others.append(entry)
    spec = importlib.machinery.PathFinder.find_spec("agents", others)
    if spec is None or spec.loader is None:
        raise ImportError(
            f"'agents' here is the source folder of hsv_gym's agents ({here / 'agents'}), "
            f"installed as {_INSTALLED_NAME!r}: use 'import {_INSTALLED_NAME}' "
            f"(e.g. 'from {_INSTALLED_NAME}.train import train'); no other 'agents' "
            "module is installed", name="agents")
    module = importlib.util.module_from_spec(spec)
    sys.modules["agents"] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        sys.modules.pop("agents", None)
        raise


if __name__ == "agents":
    _defer_top_level_import()
