"""MkDocs hooks of the docs build (``mkdocs.yml`` ``hooks:``).

* The executed pages (environment figures, tutorials) must never touch the user's ROM
  cache nor build the 40 × 24 paper ROM (~10 minutes): the build runs with
  ``HSV_GYM_CACHE`` set to ``HSV_GYM_DOCS_CACHE`` when that is given (the test suite
  passes its session cache, which already holds the test ROM) or else to a fresh
  temporary folder that is removed afterwards; the pages use ``config="test"``.
* After the build, any ``*_paper_*`` artifact that appeared in that cache fails it: a
  page that silently fell back to the paper config would otherwise cost every build
  ten minutes.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

_state: dict[str, Any] = {}


def _artifacts(cache: Path) -> set[str]:
    return {p.name for p in cache.glob("*_paper*_*")} if cache.is_dir() else set()


def on_startup(**kwargs: Any) -> None:
    given = os.environ.get("HSV_GYM_DOCS_CACHE")
    if given:
        cache = Path(given)
        cache.mkdir(parents=True, exist_ok=True)
        _state["tmp"] = None
    else:
        cache = Path(tempfile.mkdtemp(prefix="hsv_gym_docs_cache_"))
        _state["tmp"] = cache
    os.environ["HSV_GYM_CACHE"] = str(cache)
    os.environ.setdefault("MPLBACKEND", "Agg")
    _state["cache"] = cache
    _state["before"] = _artifacts(cache)


def on_post_build(**kwargs: Any) -> None:
    cache: Path = _state["cache"]
    new = sorted(_artifacts(cache) - _state["before"])
    if new:
        raise RuntimeError("the docs build built paper-config artifacts "
                           f"({', '.join(new)}): executed pages must use config='test'")


def on_shutdown(**kwargs: Any) -> None:
    tmp = _state.get("tmp")
    if tmp is not None:
        shutil.rmtree(tmp, ignore_errors=True)
