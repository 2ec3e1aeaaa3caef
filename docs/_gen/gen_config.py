"""Configuration schema, generated from the pydantic models of ``hsv_gym.config``.

Appends to the hand-written ``docs/reference/config.md`` one table per section of
:class:`hsv_gym.config.HsvConfig` (in field order): the YAML key, type, default, allowed
range (from the field constraints; angles also in degrees), unit (the ``[unit]`` of the
field description: every float field carries one), the values of the shipped presets
(``envs_config/paper.yaml``, ``test.yaml``) and the description. A field added to a model
appears here without a docs edit.
"""

from __future__ import annotations

import math
import re
import sys
import typing
from pathlib import Path
from typing import Any

import annotated_types as at
import mkdocs_gen_files
from pydantic import BaseModel

sys.path.insert(0, str(Path(__file__).resolve().parent))
from rst2md import convert, inline  # noqa: E402

PAGE = "reference/config.md"
PRESETS = ("paper", "test")
UNIT = re.compile(r"\s*\[([^\]]+)\]\s*")
_BOUNDS = ((at.Gt, "gt", ">"), (at.Ge, "ge", "≥"), (at.Lt, "lt", "<"), (at.Le, "le", "≤"))


def unit_of(description: str | None) -> tuple[str, str]:
    """(unit, description without it) from a description ending in ``[unit]``."""
    text = description or ""
    found = list(UNIT.finditer(text))
    if not found:
        return "", text
    m = found[-1]
    return m.group(1), (text[:m.start()] + " " + text[m.end():]).strip()


def _num(x: float, unit: str) -> str:
    s = f"{x:.6g}"
    if unit in ("rad", "rad/s") and x != 0:
        s += f" ({math.degrees(x):.4g}°)"
    return s


def _value(v: Any, unit: str) -> str:
    if isinstance(v, bool) or v is None:
        return f"`{v}`"
    if isinstance(v, float | int) and not isinstance(v, bool):
        return _num(float(v), unit) if isinstance(v, float) else str(v)
    if isinstance(v, tuple | list):
        return "(" + ", ".join(_value(x, unit) for x in v) + ")"
    return f"`{v}`"


def range_of(info: Any, unit: str) -> str:
    parts = []
    for kind, attr, sym in _BOUNDS:
        for meta in info.metadata:
            if isinstance(meta, kind):
                parts.append(f"{sym} {_num(getattr(meta, attr), unit)}")
    pattern = next((getattr(m, "pattern", None) for m in info.metadata
                    if getattr(m, "pattern", None)), None)
    if pattern:
        parts.append(f"`{pattern}`")
    ann = info.annotation
    if typing.get_origin(ann) is typing.Literal:
        parts.append(" \\| ".join(f"`{a}`" for a in typing.get_args(ann)))
    return ", ".join(parts)


def type_of(ann: Any) -> str:
    if typing.get_origin(ann) is typing.Literal:
        return "str"
    name = getattr(ann, "__name__", None)
    if name and not typing.get_args(ann):
        return name
    return str(ann).replace("typing.", "")


def _sub_models(model: type[BaseModel]) -> list[tuple[str, type[BaseModel]]]:
    return [(k, f.annotation) for k, f in model.model_fields.items()
            if isinstance(f.annotation, type) and issubclass(f.annotation, BaseModel)]


def _yaml_key(key: str, unit: str) -> str:
    if unit in ("rad", "rad/s"):
        return f"`{key}` (or `{key}_deg`)"
    if unit == "m" and "altitude" in key:
        return f"`{key}` (or `{key}_km`)"
    return f"`{key}`"


def _checks(model: type[BaseModel]) -> list[str]:
    out = []
    for dec in model.__pydantic_decorators__.model_validators.values():
        doc = getattr(dec.func, "__doc__", None)
        if doc:
            out.append(" ".join(doc.split()))
    return out


def section(path: str, model: type[BaseModel], presets: dict[str, Any]) -> str:
    rows = []
    for key, info in model.model_fields.items():
        if isinstance(info.annotation, type) and issubclass(info.annotation, BaseModel):
            continue
        unit, desc = unit_of(info.description)
        default = "required" if info.is_required() else _value(info.default, unit)
        vals = [_value(getattr(p, key), unit) for p in presets.values()]
        rows.append(" | ".join(["", _yaml_key(key, unit), type_of(info.annotation), default,
                                range_of(info, unit), unit or "–", *vals,
                                inline(desc).replace("|", r"\|"), ""]).strip())
    head = ["key", "type", "default", "allowed", "unit", *(f"{n}.yaml" for n in presets),
            "description"]
    table = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head), *rows]
    doc = convert((model.__doc__ or "").strip())
    checks = [f"Also checked: {inline(c)}" for c in _checks(model)]
    title = f"`{path}`" if path else "top level"
    return "\n".join([f"### {title} — `{model.__name__}`", "", doc, "", *checks, "",
                      *table, ""])


def main() -> None:
    from hsv_gym.config import HsvConfig, load_config

    cfgs = {n: load_config(n) for n in PRESETS}
    out = ["", "## Schema", "",
           "Generated from the pydantic models of `hsv_gym.config` (`docs/_gen/gen_config.py`)."
           " Units are SI and angles radians inside; *allowed* is what validation accepts"
           " (a value outside fails at load time with a `ConfigError` naming the field). The"
           " preset columns are the values the shipped files load to.", ""]
    out.append(section("", HsvConfig, cfgs))
    for key, model in _sub_models(HsvConfig):
        out.append(section(key, model, {n: getattr(c, key) for n, c in cfgs.items()}))
    with mkdocs_gen_files.open(PAGE, "a") as fh:
        fh.write("\n".join(out))


main()
