"""Command-line reference, generated from the argparse parsers of ``hsv_gym.cli``.

Appends to the hand-written ``docs/reference/cli.md``: a table of the commands, then per
command its usage line, description, options (flags, value, default, help — what
``hsv-gym <command> --help`` prints) and the docstring of its module. A command added to
``hsv_gym.cli.COMMANDS`` appears here without a docs edit.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import mkdocs_gen_files

sys.path.insert(0, str(Path(__file__).resolve().parent))
from rst2md import convert, inline  # noqa: E402

PAGE = "reference/cli.md"


def _cell(text: str) -> str:
    return inline(" ".join(text.split())).replace("|", r"\|")


def _subparsers(parser: argparse.ArgumentParser) -> argparse._SubParsersAction:
    """The subcommand action of the top-level parser (argparse has no public accessor)."""
    return next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))


def _options(p: argparse.ArgumentParser) -> str:
    rows = []
    for a in p._actions:
        if isinstance(a, argparse._HelpAction) or a.help == argparse.SUPPRESS:
            continue
        name = ", ".join(f"`{s}`" for s in a.option_strings) or f"`{a.metavar or a.dest}`"
        if a.choices is not None:
            value = " \\| ".join(f"`{c}`" for c in a.choices)
        elif a.nargs == 0:
            value = "flag"
        else:
            value = f"`{a.metavar or a.dest.upper()}`"
        if a.default in (None, False, argparse.SUPPRESS) or a.nargs == 0:
            default = "" if not a.required else "required"
        else:
            default = f"`{a.default}`"
        help_text = (a.help or "") % {**vars(a), "prog": p.prog}
        rows.append(f"| {name} | {value} | {default} | {_cell(help_text)} |")
    if not rows:
        return ""
    return "\n".join(["| option | value | default | description |", "|---|---|---|---|", *rows])


def _command(name: str, p: argparse.ArgumentParser) -> str:
    func = p.get_default("func")
    module = sys.modules.get(getattr(func, "__module__", ""), None)
    usage = p.format_usage().removeprefix("usage: ").strip()
    parts = [f"## `hsv-gym {name}` {{#{name}}}", "", "```text", usage, "```", ""]
    if p.description:
        parts += [convert(p.description), ""]
    if opts := _options(p):
        parts += [opts, ""]
    if module is not None and module.__doc__:
        mod = module.__name__
        parts += [f"Module [`{mod}`][{mod}]:", "", convert(module.__doc__.strip(), level=2), ""]
    return "\n".join(parts)


def main() -> None:
    os.environ["COLUMNS"] = "88"  # stable usage line wrapping
    from hsv_gym.cli import build_parser

    parser = build_parser()
    sub = _subparsers(parser)
    commands = dict(sub.choices)
    helps = {a.dest: a.help or "" for a in sub._choices_actions}
    top = parser.format_usage().removeprefix("usage: ").strip()
    out = ["", "## Commands", "", "```text", top, "```", "",
           "| command | what it does |", "|---|---|",
           *(f"| [`hsv-gym {n}`](#{n}) | {_cell(helps.get(n, ''))} |" for n in commands), ""]
    out += [_command(n, p) for n, p in commands.items()]
    with mkdocs_gen_files.open(PAGE, "a") as fh:
        fh.write("\n".join(out))


main()
