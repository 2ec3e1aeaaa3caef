"""Turn the reStructuredText markup of hsv_gym's docstrings into Markdown for MkDocs.

The docstrings are written for ``help()`` and Sphinx habits: ````code````, the roles
``:func:`x```, ``:class:`x```, ``:meth:``, ``:mod:``, ``:attr:``, ``:data:``, ``:exc:``,
``:math:`x```, the ``.. math::`` directive, ``text::`` literal blocks and ``>>>`` doctest
lines; the env class docstrings add Gymnasium's Markdown sections and tables. MkDocs
renders Markdown, so :func:`convert` rewrites only that markup, line by line, and leaves
everything else as it is:

* ````x```` → `` `x` ``; ``:math:`x``` → ``$x$`` (MathJax through ``pymdownx.arithmatex``);
* a cross-reference role → an *optional* autorefs link (``<autoref optional ...>``): a
  link where the target is rendered on the site, plain code where it is not (a private
  helper, a third-party class), never a broken-link warning;
* ``.. math::`` blocks → ``$$ … $$`` (one per blank-line-separated equation);
* ``text::`` + indented block → ``text:`` + a fenced code block; ``>>>`` runs → ``pycon``
  fences;
* an underlined section title (``Title`` over ``-----``) → ``**Title**`` for the field
  sections of NumPy docstrings (Parameters, Returns, Raises, Attributes, ...) and a
  Markdown heading otherwise (``=`` → ``#``, ``-`` → ``##``, ``~`` → ``###``); inside a
  field section, ``name : description`` lines become list items;
* a ``*`` glued to the end of a word (``K*(T)``, ``k*_uu``) → ``\\*``, so that two of them
  in one paragraph do not turn the text between them into italics.

``resolve(name) -> full.dotted.name`` (optional) maps the target of a role to the
identifier autorefs knows (the griffe extension passes the object's own scope).
"""

from __future__ import annotations

import re
from collections.abc import Callable

__all__ = ["convert", "inline"]

Resolver = Callable[[str], str]

_ROLE = re.compile(r":(func|class|meth|mod|attr|data|exc|obj|math):`([^`]+)`")
_DOUBLE = re.compile(r"``(.+?)``")
#: protected spans of already-Markdown text: code spans, $…$ math, raw autoref HTML
_PROTECTED = re.compile(r"(`+)(?:.+?)\1|\$[^$\s][^$]*?\$|<autoref [^>]*>.*?</autoref>")
_INDENT = re.compile(r"^(\s*)")
_LIST_ITEM = re.compile(r"^([*+-]|\d+\.)\s")
_UNDERLINE = {"=": "#", "-": "##", "~": "###"}
_FIELD_SECTIONS = {"parameters", "other parameters", "returns", "yields", "raises", "warns",
                   "attributes", "see also", "notes", "references", "example", "examples"}
_FIELD = re.compile(r"^([A-Za-z_*][\w*]*(?:\s*,\s*[A-Za-z_*][\w*]*)*)\s+:\s+(.*)$")


def _xref(target: str, resolve: Resolver | None) -> str:
    short = target.startswith("~")
    target = target.lstrip("~.")
    shown = target.rsplit(".", 1)[-1] if short else target
    head, _, rest = target.partition(".")
    ident = target
    if resolve is not None:
        try:
            ident = resolve(head) + (f".{rest}" if rest else "")
        except Exception:  # not resolvable from here: keep the name as written
            ident = target
    return f'<autoref identifier="{ident}" optional><code>{shown}</code></autoref>'


def _code(text: str) -> str:
    if "`" in text:
        return f"`` {text} ``"
    return f"`{text}`"


def inline(text: str, resolve: Resolver | None = None) -> str:
    """Convert the inline markup of one line (roles, double backticks, glued stars)."""

    def role(m: re.Match[str]) -> str:
        kind, body = m.group(1), m.group(2)
        if kind == "math":
            return f"${body.strip()}$"
        return _xref(body, resolve)

    text = _ROLE.sub(role, text)
    text = _DOUBLE.sub(lambda m: _code(m.group(1)), text)
    out, pos = [], 0
    state = {"open": False}
    for m in _PROTECTED.finditer(text):
        out.append(_stars(text[pos:m.start()], state))
        out.append(m.group(0))
        pos = m.end()
    out.append(_stars(text[pos:], state))
    return "".join(out)


def _stars(text: str, state: dict[str, bool]) -> str:
    """Escape the ``*`` glued to a word (``K*(T)``) unless it closes an ``*emphasis*``
    opened earlier on the line (``state["open"]``)."""
    out = []
    for k, ch in enumerate(text):
        if ch != "*" or text[k - 1:k] == "*" or text[k + 1:k + 2] == "*":
            out.append(ch)
            continue
        before, after = text[k - 1:k], text[k + 1:k + 2]
        if not before or before.isspace() or before in "([{\"'":
            state["open"] = bool(after) and not after.isspace()  # opens *emphasis*
            out.append(ch)
        elif state["open"]:
            state["open"] = False  # closes it
            out.append(ch)
        else:
            out.append("\\*")
    return "".join(out)


def _indent(line: str) -> int:
    return len(_INDENT.match(line).group(1))  # type: ignore[union-attr]


def _block(lines: list[str], start: int, base: int) -> tuple[list[str], int]:
    """The lines from ``start`` indented deeper than ``base`` (blank lines included, the
    trailing ones dropped) and the index after them."""
    j = start
    while j < len(lines) and (not lines[j].strip() or _indent(lines[j]) > base):
        j += 1
    body = lines[start:j]
    while body and not body[-1].strip():
        body.pop()
        j -= 1
    return body, j


def _dedent(body: list[str]) -> list[str]:
    width = min((_indent(ln) for ln in body if ln.strip()), default=0)
    return [ln[width:] if ln.strip() else "" for ln in body]


_OPEN_ROLE = re.compile(r":\w+:`[^`]*$")


def _open_span(line: str) -> bool:
    """Whether ``line`` leaves a ````code```` span or a role open (closed on the next line)."""
    return line.count("``") % 2 == 1 or bool(_OPEN_ROLE.search(line))


def _join_split_spans(doc: str) -> str:
    """Join the lines that a ````code```` span or a role runs across onto one line."""
    out: list[str] = []
    for line in doc.splitlines():
        if out and _open_span(out[-1]):
            out[-1] = f"{out[-1].rstrip()} {line.strip()}"
        else:
            out.append(line)
    return "\n".join(out)


def convert(doc: str, resolve: Resolver | None = None, level: int = 0) -> str:
    """Markdown for the docstring ``doc`` (already dedented, as ``inspect.getdoc`` gives);
    ``level`` demotes the headings made from underlined titles by that many levels."""
    lines = _join_split_spans(doc.expandtabs()).splitlines()
    out: list[str] = []
    field_indent: int | None = None  # base indent of the NumPy field section we are in
    i = 0
    while i < len(lines):
        line = lines[i]
        stripped = line.strip()
        ind = " " * _indent(line)
        under = lines[i + 1].strip() if i + 1 < len(lines) else ""
        if (stripped and len(under) >= len(stripped) and set(under) <= set(_UNDERLINE)
                and len(set(under)) == 1 and not set(stripped) <= set(_UNDERLINE)):
            title = inline(stripped, resolve)
            if stripped.lower() in _FIELD_SECTIONS:
                field_indent = _indent(line)
                out += ["", f"{ind}**{title}**", ""]
            else:
                field_indent = None
                out += ["", f"{ind}{'#' * level}{_UNDERLINE[under[0]]} {title}", ""]
            i += 2
            continue
        if field_indent is not None and stripped and _indent(line) <= field_indent:
            m = _FIELD.match(stripped)
            if _indent(line) < field_indent:
                field_indent = None
            elif m:
                names = ", ".join(f"`{n.strip()}`" for n in m.group(1).split(","))
                out.append(f"{ind}- {names} — {inline(m.group(2), resolve)}")
                i += 1
                continue
        if stripped.startswith(".. math::"):
            first = stripped[len(".. math::"):].strip()
            body, i = _block(lines, i + 1, _indent(line))
            eqs: list[list[str]] = [[first]] if first else [[]]
            for ln in _dedent(body):
                if ln.strip():
                    eqs[-1].append(ln)
                elif eqs[-1]:
                    eqs.append([])
            for eq in (e for e in eqs if e):
                out += ["", f"{ind}$$", *(f"{ind}{ln}" for ln in eq), f"{ind}$$", ""]
            continue
        if stripped.startswith(">>>"):
            j = i
            while j < len(lines) and lines[j].strip() and _indent(lines[j]) >= len(ind):
                j += 1
            out += [f"{ind}```pycon", *(ln[len(ind):] for ln in lines[i:j]), f"{ind}```"]
            i = j
            continue
        if stripped.endswith("::") and not stripped.startswith(".."):
            body, j = _block(lines, i + 1, _indent(line))
            if body and any(ln.strip() for ln in body):
                text = stripped[:-2].rstrip()
                if text:
                    out.append(ind + inline(text + ":", resolve))
                code = _dedent(body)
                while code and not code[0].strip():
                    code.pop(0)
                # a literal block of a list item belongs inside it (4-space content indent)
                fence = ind + "    " if _LIST_ITEM.match(stripped) else ind
                out += ["", f"{fence}```text", *(f"{fence}{ln}" if ln else "" for ln in code),
                        f"{fence}```", ""]
                i = j
                continue
        nxt = lines[i + 1] if i + 1 < len(lines) else ""
        if (stripped and nxt.strip() and _indent(nxt) > _indent(line)
                and not _LIST_ITEM.match(stripped) and not stripped.startswith("|")
                and field_indent is None and not stripped.endswith(":")):
            # a reST definition list item: the term, then its indented body
            body, j = _block(lines, i + 1, _indent(line))
            out += ["", f"{ind}**{inline(stripped, resolve)}**", ""]
            sub = convert("\n".join(_dedent(body)), resolve, level)
            out += [ind + ln if ln else "" for ln in sub.splitlines()]
            out.append("")
            i = j
            continue
        out.append(inline(line, resolve))
        i += 1
    return "\n".join(out)
