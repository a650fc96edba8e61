"""The edits a variant (``extends``) applies to its base's tree: wrap, insert, remove.

:func:`wrap`, :func:`insert` and :func:`remove` transform a tree and never change
their input (nodes are frozen; explicit stacks, so any depth). The ``read_*``
functions read one edit entry of a spec, check every field with a located error,
and apply it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import yaml

from cdp_symbolic.errors import Location, suggest
from cdp_symbolic.htn.model import MAX_DEPTH, Node, NodeKind
from cdp_symbolic.htn.network import COMPOSITE, parse_node, parse_nodes
from cdp_symbolic.htn.yamlread import Ctx, describe

WRAP_KEYS = ("kind", "nodes", "at", "id", "interleave")
INSERT_KEYS = ("into", "at", "nodes")


@dataclass(frozen=True, slots=True)
class Wrap:
    """Put the tree under a new composite beside ``nodes`` (after it, or before it)."""

    kind: NodeKind
    nodes: tuple[Node, ...]
    before: bool = False
    id: str | None = None
    interleave: bool = True
    where: Location = Location()


def wrap(root: Node, w: Wrap) -> Node:
    """``w.kind[root, *nodes]`` (or ``w.kind[*nodes, root]`` with ``at: start``)."""
    kids = (*w.nodes, root) if w.before else (root, *w.nodes)
    return Node(w.kind, children=kids, interleave=w.interleave, id=w.id, where=w.where)


def find(root: Node, ident: str) -> Node | None:
    """The composite with id ``ident``, or None."""
    return next((n for n in root.walk() if n.id == ident and n.kind is not NodeKind.STEP), None)


def insert(root: Node, into: str, pos: int, nodes: tuple[Node, ...]) -> Node | None:
    """Copy of ``root`` with ``nodes`` before child ``pos`` of the composite ``into``."""
    path = _path_to(root, lambda n: n.id == into and n.kind is not NodeKind.STEP)
    if path is None:
        return None
    target = path[-1][0]
    kids = list(target.children)
    kids[pos:pos] = nodes
    return _rebuild(path, replace(target, children=tuple(kids)))


def remove(root: Node, stepname: str) -> Node | None:
    """Copy of ``root`` without the step; composites left empty disappear.

    Post-order over an explicit stack, so any depth works.
    """
    out: dict[int, Node | None] = {}
    todo: list[tuple[Node, bool]] = [(root, False)]
    while todo:
        n, expanded = todo.pop()
        if n.kind is NodeKind.STEP:
            out[id(n)] = None if n.step == stepname else n
        elif not expanded:
            todo.append((n, True))
            todo.extend((c, False) for c in n.children)
        else:
            kept = tuple(k for k in (out[id(c)] for c in n.children) if k is not None)
            out[id(n)] = replace(n, children=kept) if kept else None
    return out[id(root)]


def _path_to(root: Node, hit) -> list[tuple[Node, int]] | None:
    """[(node, index of the next node among its children), ...] down to the first hit."""
    todo: list[list[tuple[Node, int]]] = [[(root, -1)]]
    while todo:
        path = todo.pop()
        node = path[-1][0]
        if hit(node):
            return path
        for i in range(len(node.children) - 1, -1, -1):
            todo.append([*path[:-1], (node, i), (node.children[i], -1)])
    return None


def _rebuild(path: list[tuple[Node, int]], new: Node) -> Node:
    for parent, i in reversed(path[:-1]):
        new = replace(parent, children=parent.children[:i] + (new,) + parent.children[i + 1 :])
    return new


def _depth_ok(ctx: Ctx, htn: Node, entry: yaml.Node, edit: str) -> Node:
    depth = htn.depth()
    if depth > MAX_DEPTH:
        raise ctx.err(
            entry,
            f"network nested too deep: this {edit} makes it {depth} levels of "
            f"chain/clique/choice, expected at most {MAX_DEPTH}",
        )
    return htn


def _keys(
    ctx: Ctx, y: yaml.Node, what: str, allowed: tuple[str, ...], required: tuple[str, ...]
) -> dict[str, tuple[yaml.Node, yaml.Node]]:
    a_what = f"an {what}" if what[0] in "aeiou" else f"a {what}"
    m = ctx.mapping(y, a_what)
    for key, (kn, _) in m.items():
        if key not in allowed:
            raise ctx.err(
                kn,
                f"unknown {what} key {key!r}: expected one of {', '.join(allowed)}",
                hint=suggest(key, allowed),
            )
    missing = [k for k in required if k not in m]
    if missing:
        need = " and ".join(repr(k) for k in required)
        raise ctx.err(y, f"{a_what} needs {need}, found no {' or '.join(map(repr, missing))}")
    return m


def read_wrap(ctx: Ctx, htn: Node, entry: yaml.Node) -> Node:
    m = _keys(ctx, entry, "wrap", WRAP_KEYS, ("kind", "nodes"))
    kn = m["kind"][1]
    kind = ctx.scalar(kn, "chain, clique or choice")
    if kind not in COMPOSITE:
        raise ctx.err(
            kn,
            f"wrap kind: expected chain, clique or choice, found {describe(kn)}",
            hint=suggest(kind, list(COMPOSITE)),
        )
    nodes = parse_nodes(ctx, m["nodes"][1])
    before = False
    if "at" in m:
        an = m["at"][1]
        at = ctx.scalar(an, "end or start")
        if not ctx.is_str(an) or at not in ("end", "start"):
            raise ctx.err(
                an,
                f"wrap at: expected end or start, found {describe(an)}",
                hint=suggest(at, ["end", "start"]),
            )
        before = at == "start"
    interleave = True
    if "interleave" in m:
        if kind != "clique":
            raise ctx.err(m["interleave"][0], "interleave is only valid on a clique")
        interleave = ctx.boolean(m["interleave"][1], "interleave")
    ident = None
    if "id" in m:
        ident = ctx.scalar(m["id"][1], "an id")
        taken = next((n for t in (htn, *nodes) for n in t.walk() if n.id == ident), None)
        if taken is not None:
            raise ctx.err(
                m["id"][1],
                f"wrap id {ident!r} is already used (at {taken.where}): expected a new id",
            )
    w = Wrap(COMPOSITE[kind], nodes, before, ident, interleave, ctx.loc(m["kind"][0]))
    return _depth_ok(ctx, wrap(htn, w), entry, "wrap")


def read_insert(ctx: Ctx, htn: Node, entry: yaml.Node, base_name: str) -> Node:
    m = _keys(ctx, entry, "insert", INSERT_KEYS, ("into", "nodes"))
    into_node = m["into"][1]
    into = ctx.scalar(into_node, "a node id")
    target = find(htn, into)
    if target is None:
        ids = [n.id for n in htn.walk() if n.id]
        raise ctx.err(
            into_node, f"base {base_name!r} has no node with id {into!r}", hint=suggest(into, ids)
        )
    size = len(target.children)
    pos = size
    if "at" in m:
        an = m["at"][1]
        if ctx.is_int(an) and 0 <= ctx.integer(an) <= size:
            pos = ctx.integer(an)
        elif ctx.is_str(an) and an.value in ("end", "start"):
            pos = size if an.value == "end" else 0
        else:
            hint = suggest(str(an.value), ["end", "start"]) if ctx.is_str(an) else None
            raise ctx.err(
                an,
                f"insert at: expected end, start or an index 0..{size} "
                f"({into!r} has {size} children), found {describe(an)}",
                hint=hint,
            )
    nodes = parse_nodes(ctx, m["nodes"][1])
    if not nodes:
        raise ctx.err(m["nodes"][1], "empty nodes list: expected at least one node")
    new = insert(htn, into, pos, nodes)
    assert new is not None  # the target exists
    return _depth_ok(ctx, new, entry, "insert")


def read_remove(ctx: Ctx, htn: Node, rn: yaml.Node, base_name: str) -> Node:
    ctx.scalar(rn, "a step to remove, like (gather oats)")
    name = str(parse_node(ctx, rn).step)
    if name not in htn.steps():
        raise ctx.err(
            rn,
            f"cannot remove {name}: base {base_name!r} has no such step",
            hint=suggest(name, list(htn.steps())),
        )
    pruned = remove(htn, name)
    if pruned is None:
        raise ctx.err(rn, "removing this step leaves the goal empty")
    return pruned
