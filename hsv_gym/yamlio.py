"""Reading YAML a user hands us: PyYAML's safe loader, bounded.

``yaml.safe_load`` never runs code, but it accepts documents that hurt anyway: a few
hundred bytes of nested aliases ("billion laughs") expand to billions of nodes once the
data is walked; a self-referencing alias (``a: &x [*x]``) builds a cyclic object that
later ends in a raw ``RecursionError``; a repeated key silently keeps the last value. The
loader here refuses each with a :class:`YamlError` (a ``ValueError``) that names the file,
the line and the bound:

* a file larger than ``max_bytes`` (default :data:`MAX_BYTES`) is not read;
* the document, with every alias expanded, may hold at most ``max_nodes`` nodes (default
  :data:`MAX_NODES`; counted on the composed node graph, in time linear in its size);
* an alias inside the node its anchor names (a cycle) is refused;
* a key repeated in one mapping is refused (merge keys ``<<`` keep YAML's semantics:
  explicit keys override merged ones).

Config, material, hyperparameter and tuning files all load through :func:`load_yaml`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import yaml

__all__ = ["YamlError", "load_yaml", "MAX_BYTES", "MAX_NODES"]

#: largest YAML file read [bytes] (the shipped configs are ~10 kB)
MAX_BYTES = 1 << 20
#: most nodes a document may expand to, aliases expanded (the paper config: ~1,000)
MAX_NODES = 100_000


class YamlError(ValueError):
    """A YAML file that cannot be used: unreadable, too large, not YAML, or refused by a
    bound; the message names the file (and the line where there is one)."""


def _where(node: yaml.Node | None) -> str:
    mark = getattr(node, "start_mark", None)
    return f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""


class _BoundedLoader(yaml.SafeLoader):
    """SafeLoader that refuses cyclic aliases and duplicate keys (expansion bound:
    :func:`_expanded_size`)."""

    def compose_node(self, parent: yaml.Node | None, index: Any) -> yaml.Node | None:
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            anchor = event.anchor
            if anchor in getattr(self, "_open_anchors", ()):
                raise yaml.composer.ComposerError(
                    None, None, f"alias *{anchor} refers to a node that contains it (a cycle)",
                    event.start_mark)
            return super().compose_node(parent, index)
        event = self.peek_event()
        anchor = getattr(event, "anchor", None)
        if anchor is None:
            return super().compose_node(parent, index)
        if not hasattr(self, "_open_anchors"):
            self._open_anchors: set[str] = set()
        self._open_anchors.add(anchor)
        try:
            return super().compose_node(parent, index)
        finally:
            self._open_anchors.discard(anchor)

    def construct_mapping(self, node: yaml.Node, deep: bool = False) -> dict[Any, Any]:
        if isinstance(node, yaml.MappingNode):
            seen: dict[Any, yaml.Node] = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    hash(key)
                except TypeError:
                    continue  # SafeConstructor reports unhashable keys itself
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        "while constructing a mapping", node.start_mark,
                        f"duplicate key {key!r} (first at line "
                        f"{seen[key].start_mark.line + 1})", key_node.start_mark)
                seen[key] = key_node
        return super().construct_mapping(node, deep=deep)


def _expanded_size(root: yaml.Node) -> int:
    """Nodes of the document with every alias expanded (a node reached twice counts
    twice), from a post-order pass over the distinct nodes: linear in the graph."""
    memo: dict[int, int] = {}
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        if id(node) in memo:
            continue
        if isinstance(node, yaml.SequenceNode):
            children = list(node.value)
        elif isinstance(node, yaml.MappingNode):
            children = [n for kv in node.value for n in kv]
        else:
            memo[id(node)] = 1
            continue
        if done:
            memo[id(node)] = 1 + sum(memo[id(c)] for c in children)
        else:
            stack.append((node, True))
            stack.extend((c, False) for c in children if id(c) not in memo)
    return memo[id(root)]


def load_yaml(path: str | os.PathLike[str], *, what: str = "YAML file",
              max_bytes: int = MAX_BYTES, max_nodes: int = MAX_NODES) -> Any:
    """The document of the YAML file ``path`` (None when empty), through the bounded safe
    loader (module doc). ``what`` names the file in errors ("config file", ...). Raises
    :class:`YamlError`."""
    from hsv_gym.fileio import read_bounded

    p = Path(path)
    data = read_bounded(p, what=what, max_bytes=max_bytes, error=YamlError)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise YamlError(f"{what} {p}: not UTF-8 text ({err.reason} at byte {err.start})"
                        ) from None
    loader: _BoundedLoader | None = None
    try:
        loader = _BoundedLoader(text)
        node = loader.get_single_node()
        if node is None:
            return None
        n = _expanded_size(node)
        if n > max_nodes:
            raise YamlError(f"{what} {p}: expands to {n:,} nodes with its aliases, more than "
                            f"the {max_nodes:,} allowed (nested aliases?){_where(node)}")
        return loader.construct_document(node)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
        problem = getattr(err, "problem", None) or str(err).splitlines()[0]
        syntax = (yaml.reader.ReaderError, yaml.scanner.ScannerError, yaml.parser.ParserError)
        kind = "not valid YAML" if isinstance(err, syntax) else "refused"
        raise YamlError(f"{what} {p}: {kind}{where}: {problem}") from None
    except RecursionError:
        raise YamlError(f"{what} {p}: nested too deeply") from None
    finally:
        if loader is not None:
            loader.dispose()
