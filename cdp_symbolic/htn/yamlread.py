"""Bounded YAML reading for spec files: node graphs with marks, never objects.

:func:`compose` replaces ``yaml.compose``. It builds the same node graph from the
parser's events, but with an explicit stack instead of recursion, and it refuses

- nesting deeper than :data:`MAX_YAML_DEPTH` lists and mappings, and
- more than :data:`MAX_YAML_NODES` nodes once aliases are expanded (each alias
  counts as the whole subtree it stands for, so a "billion laughs" stops at the
  alias that crosses the limit, after work linear in the text).

:class:`Ctx` reads the composed nodes with located errors (``path:line:col``).
"""

from __future__ import annotations

from pathlib import Path

import yaml
from yaml.constructor import SafeConstructor

from cdp_symbolic.errors import CdpInputError, Location, line_col_of
from cdp_symbolic.htn.model import MAX_DEPTH

MAX_SPEC_BYTES = 1_000_000
"""Bytes a spec file (or a study file) may hold: 40 times the kitchen's 30 recipes."""
MAX_YAML_NODES = 100_000
"""Nodes (scalars, lists, mappings and mapping keys) a spec file may expand to."""
MAX_YAML_DEPTH = 256
"""Lists and mappings a spec file may nest inside each other."""

_BOOL = "tag:yaml.org,2002:bool"
_INT = "tag:yaml.org,2002:int"
_STR = "tag:yaml.org,2002:str"


def _located(path: Path, mark: yaml.Mark | None, msg: str) -> CdpInputError:
    return CdpInputError(
        msg, path=path, line=mark.line + 1 if mark else None, col=mark.column + 1 if mark else None
    )


class _Open:
    """A list or mapping whose end event has not come yet."""

    __slots__ = ("key", "node", "size")

    def __init__(self, node: yaml.CollectionNode) -> None:
        self.node, self.size, self.key = node, 1, None


def compose(text: str, path: Path) -> yaml.Node | None:
    """The root node of the one YAML document in ``text`` (None if there is none)."""
    try:
        loader = yaml.SafeLoader(text)  # refuses a control character (NUL) at once
    except yaml.reader.ReaderError as err:
        line, col = line_col_of(text, err.position)
        raise CdpInputError(
            f"expected YAML text, found the control character U+{err.character:04X}",
            path,
            line,
            col,
        ) from err
    try:
        return _compose(loader, path)
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        raise _located(path, mark, f"YAML syntax error: {err.problem or err.context}") from err
    except yaml.YAMLError as err:
        raise CdpInputError(f"YAML error: {err}", path=path) from err
    finally:
        loader.dispose()


def _compose(loader: yaml.SafeLoader, path: Path) -> yaml.Node | None:
    loader.get_event()  # stream start
    if loader.check_event(yaml.StreamEndEvent):
        return None
    loader.get_event()  # document start
    anchors: dict[str, yaml.Node] = {}
    sizes: dict[int, int] = {}  # id(node) -> expanded size, for every finished node
    stack: list[_Open] = []
    total = 0
    root: yaml.Node | None = None
    while root is None:
        ev = loader.get_event()
        if isinstance(ev, yaml.AliasEvent):
            node = anchors.get(ev.anchor)
            if node is None:
                raise _located(
                    path,
                    ev.start_mark,
                    f"undefined alias *{ev.anchor}: expected "
                    f"an anchor &{ev.anchor} earlier in this file",
                )
            if id(node) not in sizes:
                raise _located(
                    path,
                    ev.start_mark,
                    f"alias *{ev.anchor} sits inside the node "
                    "it names: a recursive alias has no finite expansion",
                )
            size = sizes[id(node)]
            total += size
            if total > MAX_YAML_NODES:
                raise _located(
                    path,
                    ev.start_mark,
                    f"alias *{ev.anchor} stands for {size} "
                    f"YAML nodes and expands the file past {MAX_YAML_NODES} nodes, "
                    "the limit for one spec file",
                )
        elif isinstance(ev, (yaml.ScalarEvent, yaml.CollectionStartEvent)):
            total += 1
            if total > MAX_YAML_NODES:
                raise _located(
                    path,
                    ev.start_mark,
                    f"the file has more than {MAX_YAML_NODES} "
                    "YAML nodes, the limit for one spec file",
                )
            node = _new_node(loader, ev)
            if ev.anchor is not None:
                if ev.anchor in anchors:
                    first = anchors[ev.anchor].start_mark.line + 1
                    raise _located(
                        path,
                        ev.start_mark,
                        f"duplicate anchor &{ev.anchor} (first "
                        f"at line {first}): expected a new name",
                    )
                anchors[ev.anchor] = node
            if isinstance(node, yaml.CollectionNode):
                if len(stack) >= MAX_YAML_DEPTH:
                    raise _located(
                        path,
                        ev.start_mark,
                        f"YAML nested deeper than "
                        f"{MAX_YAML_DEPTH} lists and mappings, the limit for spec "
                        f"files (a network may nest {MAX_DEPTH} chain/clique/choice)",
                    )
                stack.append(_Open(node))
                continue
            size = sizes[id(node)] = 1
        else:  # the end of a list or mapping
            done = stack.pop()
            node, size = done.node, done.size
            node.end_mark = ev.end_mark
            sizes[id(node)] = size
        if not stack:
            root = node
            continue
        top = stack[-1]
        top.size += size
        if isinstance(top.node, yaml.SequenceNode):
            top.node.value.append(node)
        elif top.key is None:
            top.key = node
        else:
            top.node.value.append((top.key, node))
            top.key = None
    loader.get_event()  # document end
    if not loader.check_event(yaml.StreamEndEvent):
        ev = loader.get_event()
        raise _located(path, ev.start_mark, "expected a single YAML document, found another")
    return root


def _new_node(loader: yaml.SafeLoader, ev: yaml.NodeEvent) -> yaml.Node:
    if isinstance(ev, yaml.ScalarEvent):
        tag = (
            ev.tag
            if ev.tag not in (None, "!")
            else loader.resolve(yaml.ScalarNode, ev.value, ev.implicit)
        )
        return yaml.ScalarNode(tag, ev.value, ev.start_mark, ev.end_mark, style=ev.style)
    cls = yaml.SequenceNode if isinstance(ev, yaml.SequenceStartEvent) else yaml.MappingNode
    tag = ev.tag if ev.tag not in (None, "!") else loader.resolve(cls, None, ev.implicit)
    return cls(tag, [], ev.start_mark, None, flow_style=ev.flow_style)


def describe(node: yaml.Node) -> str:
    """What a node is, for "found ..." messages: ``the string 'yes please'``, ``a list``."""
    if isinstance(node, yaml.SequenceNode):
        return "a list"
    if isinstance(node, yaml.MappingNode):
        return "a mapping"
    if node.tag == _BOOL:
        return f"the boolean {node.value}"
    if node.tag == _INT:
        return f"the integer {node.value}"
    if node.tag == _STR:
        return f"the string {node.value!r}"
    return f"the scalar {node.value!r}"


class Ctx:
    """Typed reading of one spec file's nodes; every error carries ``path:line:col``."""

    def __init__(self, path: Path, text: str = "") -> None:
        self.path, self.text = path, text  # the file's text: atoms are found in it

    def err(self, node: yaml.Node | None, msg: str, hint: str | None = None) -> CdpInputError:
        mark = node.start_mark if node is not None else None
        return CdpInputError(
            msg,
            path=self.path,
            line=mark.line + 1 if mark else None,
            col=mark.column + 1 if mark else None,
            hint=hint,
        )

    def loc(self, node: yaml.Node) -> Location:
        return Location(self.path, node.start_mark.line + 1, node.start_mark.column + 1)

    def mapping(self, node: yaml.Node, what: str) -> dict[str, tuple[yaml.Node, yaml.Node]]:
        if not isinstance(node, yaml.MappingNode):
            raise self.err(node, f"expected a mapping for {what}, found {describe(node)}")
        out: dict[str, tuple[yaml.Node, yaml.Node]] = {}
        for k, v in node.value:
            key = self.scalar(k, "a key")
            if key in out:
                raise self.err(k, f"duplicate key {key!r} in {what}")
            out[key] = (k, v)
        return out

    def scalar(self, node: yaml.Node, what: str) -> str:
        if not isinstance(node, yaml.ScalarNode):
            raise self.err(node, f"expected {what}, found {describe(node)}")
        return str(node.value)

    def seq(self, node: yaml.Node, what: str) -> list[yaml.Node]:
        if not isinstance(node, yaml.SequenceNode):
            raise self.err(node, f"expected a list for {what}, found {describe(node)}")
        return list(node.value)

    def boolean(self, node: yaml.Node, key: str) -> bool:
        """A YAML boolean (``true``/``false``, unquoted); a quoted "true" is a string."""
        if not isinstance(node, yaml.ScalarNode) or node.tag != _BOOL:
            raise self.err(
                node, f"{key}: expected a YAML boolean (true or false), found {describe(node)}"
            )
        return bool(SafeConstructor.bool_values[str(node.value).lower()])

    def is_str(self, node: yaml.Node) -> bool:
        return isinstance(node, yaml.ScalarNode) and node.tag == _STR

    def is_int(self, node: yaml.Node) -> bool:
        return isinstance(node, yaml.ScalarNode) and node.tag == _INT

    def integer(self, node: yaml.ScalarNode) -> int:
        return int(SafeConstructor().construct_yaml_int(node))
