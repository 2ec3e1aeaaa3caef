"""The tables of the env manuals, generated from the MDP and kwargs tables.

An env class's docstring carries markers on lines of their own — ``@observation_table@``,
``@reward_table@``, ``@termination_table@``, ``@arguments_table@`` — that
:func:`document_env` replaces (at class creation, so ``help(env)``, the docs site and the
code never disagree).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from hsv_gym.envs import mdp as M
from hsv_gym.envs.kwargs import arguments_table

if TYPE_CHECKING:
    from hsv_gym.envs.variants import EnvVariant

__all__ = ["observation_table", "reward_table", "termination_table", "document_env"]


def _bounds(b: M.ObsBlock) -> str:
    return f"±{b.high:g}" if b.low == -b.high else f"[{b.low:g}, {b.high:g}]"


def observation_table() -> str:
    """Markdown table of :data:`hsv_gym.envs.mdp.OBSERVATION` (sizes in m, the ROM's
    number of Ritz coordinates)."""
    rows = ["| Name | Size | Element(s) | Scale | Bounds | Unit of the physical value |",
            "|------|------|------------|-------|--------|----------------------------|"]
    for b in M.OBSERVATION:
        rows.append(f"| `{b.name}` | {b.size} | {b.elements} | {b.scale} | {_bounds(b)} | "
                    f"{b.unit} |")
    return "\n".join(rows)


def reward_table() -> str:
    """Markdown table of :data:`hsv_gym.envs.mdp.REWARD_TERMS`."""
    formed = {"substep_mean": "mean over the control period's substeps",
              "control_step": "once per control step", "termination": "when terminated"}
    rows = ["| `info` key | Term | Weight kwarg (default) | Formed |",
            "|------------|------|------------------------|--------|"]
    for t in M.REWARD_TERMS:
        rows.append(f"| `{t.key}` | ${t.math}$ | `{t.kwarg}` ({t.default:g}) | "
                    f"{formed[t.accumulate]} |")
    return "\n".join(rows)


def termination_table() -> str:
    """Numbered list of :data:`hsv_gym.envs.mdp.TERMINATIONS` (priority order)."""
    return "\n".join(f"{j}. ``\"{t.name}\"``: {t.condition}"
                     for j, t in enumerate(M.TERMINATIONS, start=1))


def document_env(doc: str, variant: EnvVariant | None) -> str:
    """``doc`` with its table markers replaced (indentation kept)."""
    tables = {"@observation_table@": observation_table, "@reward_table@": reward_table,
              "@termination_table@": termination_table,
              "@arguments_table@": lambda: arguments_table(
                  None if variant is None else variant.defaults)}
    out = []
    for line in doc.split("\n"):
        key = line.strip()
        if key in tables:
            indent = line[:len(line) - len(line.lstrip())]
            out += [indent + t if t else t for t in tables[key]().split("\n")]
        else:
            out.append(line)
    return "\n".join(out)
