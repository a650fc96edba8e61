"""A ``<node>`` of a spec file (a step string or a chain/clique/choice mapping) as a
:class:`Node`, with its ``path:line:col``; at most :data:`MAX_DEPTH` composites deep."""

from __future__ import annotations

import yaml

from cdp_symbolic.errors import suggest
from cdp_symbolic.htn.model import MAX_DEPTH, Node, NodeKind
from cdp_symbolic.htn.sexpr import SExprError, parse_step
from cdp_symbolic.htn.yamlread import Ctx

COMPOSITE = {"chain": NodeKind.CHAIN, "clique": NodeKind.CLIQUE, "choice": NodeKind.CHOICE}


def parse_node(ctx: Ctx, y: yaml.Node, depth: int = 1) -> Node:
    """A ``<node>``; ``depth`` counts the composites from the root down to ``y``."""
    if isinstance(y, yaml.ScalarNode):
        try:
            name, args = parse_step(str(y.value))
        except SExprError as err:
            raise ctx.err(y, str(err)) from err
        text = "(" + " ".join((name, *args)) + ")"
        return Node(NodeKind.STEP, step=text, where=ctx.loc(y))
    if depth > MAX_DEPTH:
        raise ctx.err(
            y,
            f"network nested too deep: expected at most {MAX_DEPTH} levels of "
            f"chain/clique/choice, found a level {depth} here",
        )
    m = ctx.mapping(y, "a node")
    kinds = [k for k in m if k in COMPOSITE]
    extra = set(m) - set(COMPOSITE) - {"id", "interleave"}
    if len(kinds) != 1 or extra:
        bad = sorted(extra) or kinds
        raise ctx.err(
            y,
            "expected a node: a step string or a mapping with exactly one of "
            f"chain/clique/choice (plus optional id, interleave), found keys {bad}",
            hint=suggest(bad[0], list(COMPOSITE)) if bad else None,
        )
    kind_key = kinds[0]
    k_node, v_node = m[kind_key]
    items = ctx.seq(v_node, kind_key)
    if not items:
        raise ctx.err(v_node, f"empty {kind_key}: expected at least one child")
    interleave = True
    if "interleave" in m:
        if kind_key != "clique":
            raise ctx.err(m["interleave"][0], "interleave is only valid on a clique")
        interleave = ctx.boolean(m["interleave"][1], "interleave")
    ident = ctx.scalar(m["id"][1], "an id") if "id" in m else None
    return Node(
        COMPOSITE[kind_key],
        children=tuple(parse_node(ctx, c, depth + 1) for c in items),
        interleave=interleave,
        id=ident,
        where=ctx.loc(k_node),
    )


def parse_nodes(ctx: Ctx, y: yaml.Node) -> tuple[Node, ...]:
    return tuple(parse_node(ctx, n) for n in ctx.seq(y, "nodes"))
