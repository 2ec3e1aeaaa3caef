"""Griffe extension: convert the reST markup of every docstring of a loaded package to
Markdown (:func:`rst2md.convert`) before mkdocstrings parses and renders it.

Roles are resolved in the scope of the object that carries the docstring
(``obj.resolve``), so ``:func:`oblique_shock``` inside ``hsv_gym.flow`` links to
``hsv_gym.flow.oblique_shock``. Loaded by ``mkdocs.yml`` (mkdocstrings ``extensions``).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import griffe

sys.path.insert(0, str(Path(__file__).resolve().parent))
from rst2md import convert  # noqa: E402


def _walk(obj: Any) -> Any:
    yield obj
    for member in obj.members.values():
        if not member.is_alias:
            yield from _walk(member)


class RstToMarkdown(griffe.Extension):
    """Rewrite ``obj.docstring.value`` for every object of the package (once)."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        for obj in _walk(pkg):
            if obj.docstring is not None:
                obj.docstring.value = convert(obj.docstring.value, obj.resolve)
