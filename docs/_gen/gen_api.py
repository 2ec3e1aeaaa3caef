"""API reference: one page per public module of ``hsv_gym`` and ``hsv_gym_agents``.

Each page is a mkdocstrings ``:::`` directive (the docstrings are the content); the
navigation is written as ``reference/api/SUMMARY.md`` for mkdocs-literate-nav. Modules
whose name starts with ``_`` and ``__main__`` are skipped.
"""

from __future__ import annotations

from pathlib import Path

import mkdocs_gen_files

ROOT = Path(__file__).resolve().parents[2]
#: installed package name → source folder
PACKAGES = {"hsv_gym": ROOT / "hsv_gym", "hsv_gym_agents": ROOT / "agents"}


def modules() -> list[tuple[tuple[str, ...], bool]]:
    """(dotted name parts, is a package) of every public module, sorted."""
    out = []
    for name, folder in PACKAGES.items():
        for path in sorted(folder.rglob("*.py")):
            parts = (name, *path.relative_to(folder).with_suffix("").parts)
            package = parts[-1] == "__init__"
            if package:
                parts = parts[:-1]
            if any(p.startswith("_") for p in parts) or "__pycache__" in path.parts:
                continue
            out.append((parts, package))
    return sorted(out)


def main() -> None:
    nav = mkdocs_gen_files.Nav()
    for parts, package in modules():
        ident = ".".join(parts)
        rel = Path(*parts, "index.md") if package else Path(*parts[:-1], f"{parts[-1]}.md")
        doc = Path("reference", "api", rel)
        nav[parts] = rel.as_posix()
        with mkdocs_gen_files.open(doc, "w") as fh:
            fh.write(f"::: {ident}\n")
    with mkdocs_gen_files.open("reference/api/SUMMARY.md", "w") as fh:
        fh.writelines(nav.build_literate_nav())


main()
