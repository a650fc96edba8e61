"""Load CC-HTN goal specs from YAML, keeping ``file:line`` for every node.

Format (see ``htn_specs/README.md``)::

    goals:
      - name: Plain Oatmeal
        condition: "(and (cooked pan))"      # optional
        htn: {chain: ["(gather oats)", {clique: [...], id: toppings}]}
      - name: Fruit Oatmeal
        extends: Plain Oatmeal
        insert: [{into: toppings, at: end, nodes: ["(gather strawberries)"]}]

YAML is read with ``yaml.compose`` on the safe loader (no object construction), so
marks give each node its line.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import yaml

from cdp_symbolic.errors import CdpInputError, Location, suggest
from cdp_symbolic.htn.model import Goal, GoalSet, Node, NodeKind
from cdp_symbolic.htn.sexpr import SExprError, parse_condition, parse_step

_GOAL_KEYS = {"name", "abstract", "extends", "condition", "htn", "insert", "remove",
              "add_condition", "description"}
_COMPOSITE = {"chain": NodeKind.CHAIN, "clique": NodeKind.CLIQUE, "choice": NodeKind.CHOICE}


def find_specs(domain_dir: Path | str) -> Path:
    """``X/domains/<name>`` -> ``X/htn_specs/<name>`` (a folder, or ``<name>.yaml``)."""
    d = Path(domain_dir).resolve()
    parts = d.parts
    if "domains" in parts:
        k = len(parts) - 1 - parts[::-1].index("domains")
        root, rel = Path(*parts[:k]), Path(*parts[k + 1:])
        for cand in (root / "htn_specs" / rel, (root / "htn_specs" / rel).with_suffix(".yaml")):
            if cand.exists():
                return cand
        want = root / "htn_specs" / rel
        raise CdpInputError(f"no CC-HTN specs for this domain: expected {want}/ or {want}.yaml",
                            path=domain_dir,
                            hint="or pass --specs PATH")
    raise CdpInputError("cannot locate the specs: the domain is not inside a domains/ folder",
                        path=domain_dir, hint="pass --specs PATH")


def spec_files(path: Path | str) -> list[Path]:
    p = Path(path)
    if p.is_dir():
        files = sorted([*p.glob("*.yaml"), *p.glob("*.yml")])
        if not files:
            raise CdpInputError("expected one or more *.yaml spec files in this folder", path=p)
        return files
    if not p.exists():
        raise CdpInputError("spec file or folder not found", path=p)
    return [p]


class _Ctx:
    def __init__(self, path: Path) -> None:
        self.path = path

    def err(self, node: yaml.Node | None, msg: str, hint: str | None = None) -> CdpInputError:
        line = node.start_mark.line + 1 if node is not None else None
        col = node.start_mark.column + 1 if node is not None else None
        return CdpInputError(msg, path=self.path, line=line, col=col, hint=hint)

    def loc(self, node: yaml.Node) -> Location:
        return Location(self.path, node.start_mark.line + 1, node.start_mark.column + 1)

    def mapping(self, node: yaml.Node, what: str) -> dict[str, tuple[yaml.Node, yaml.Node]]:
        if not isinstance(node, yaml.MappingNode):
            raise self.err(node, f"expected a mapping for {what}, found {_kind(node)}")
        out: dict[str, tuple[yaml.Node, yaml.Node]] = {}
        for k, v in node.value:
            key = self.scalar(k, "a key")
            if key in out:
                raise self.err(k, f"duplicate key {key!r} in {what}")
            out[key] = (k, v)
        return out

    def scalar(self, node: yaml.Node, what: str) -> str:
        if not isinstance(node, yaml.ScalarNode):
            raise self.err(node, f"expected {what}, found {_kind(node)}")
        return str(node.value)

    def seq(self, node: yaml.Node, what: str) -> list[yaml.Node]:
        if not isinstance(node, yaml.SequenceNode):
            raise self.err(node, f"expected a list for {what}, found {_kind(node)}")
        return list(node.value)


def _kind(node: yaml.Node) -> str:
    if isinstance(node, yaml.ScalarNode):
        return f"the scalar {node.value!r}"
    return "a list" if isinstance(node, yaml.SequenceNode) else "a mapping"


def _node(ctx: _Ctx, y: yaml.Node) -> Node:
    if isinstance(y, yaml.ScalarNode):
        try:
            name, args = parse_step(str(y.value))
        except SExprError as err:
            raise ctx.err(y, str(err)) from err
        text = "(" + " ".join((name, *args)) + ")"
        return Node(NodeKind.STEP, step=text, where=ctx.loc(y))
    m = ctx.mapping(y, "a node")
    kinds = [k for k in m if k in _COMPOSITE]
    extra = set(m) - set(_COMPOSITE) - {"id", "interleave"}
    if len(kinds) != 1 or extra:
        bad = sorted(extra) or kinds
        raise ctx.err(y, "expected a node: a step string or a mapping with exactly one of "
                         f"chain/clique/choice (plus optional id, interleave), found keys {bad}",
                      hint=suggest(bad[0], list(_COMPOSITE)) if bad else None)
    kind_key = kinds[0]
    k_node, v_node = m[kind_key]
    items = ctx.seq(v_node, kind_key)
    if not items:
        raise ctx.err(v_node, f"empty {kind_key}: expected at least one child")
    interleave = True
    if "interleave" in m:
        if kind_key != "clique":
            raise ctx.err(m["interleave"][0], "interleave is only valid on a clique")
        val = ctx.scalar(m["interleave"][1], "true or false").lower()
        if val not in ("true", "false"):
            raise ctx.err(m["interleave"][1], f"expected true or false, found {val!r}")
        interleave = val == "true"
    ident = ctx.scalar(m["id"][1], "an id") if "id" in m else None
    return Node(_COMPOSITE[kind_key], children=tuple(_node(ctx, c) for c in items),
                interleave=interleave, id=ident, where=ctx.loc(k_node))


def _insert(root: Node, into: str, at: str, nodes: tuple[Node, ...]) -> Node | None:
    """Copy of ``root`` with ``nodes`` inserted into the composite whose id is ``into``."""
    if root.id == into and root.kind is not NodeKind.STEP:
        kids = list(root.children)
        pos = len(kids) if at == "end" else 0 if at == "start" else int(at)
        kids[pos:pos] = nodes
        return replace(root, children=tuple(kids))
    for i, c in enumerate(root.children):
        new = _insert(c, into, at, nodes)
        if new is not None:
            return replace(root, children=root.children[:i] + (new,) + root.children[i + 1:])
    return None


def _remove(root: Node, stepname: str) -> Node | None:
    """Copy of ``root`` without the step; composites left empty disappear."""
    kids = []
    for c in root.children:
        if c.kind is NodeKind.STEP and c.step == stepname:
            continue
        kids.append(_remove(c, stepname) if c.kind is not NodeKind.STEP else c)
    kept = tuple(k for k in kids if k is not None)
    return replace(root, children=kept) if kept else None


class _Raw:
    def __init__(self, ctx: _Ctx, y: yaml.Node) -> None:
        self.ctx, self.y = ctx, y
        self.m = ctx.mapping(y, "a goal")
        for key, (kn, _) in self.m.items():
            if key not in _GOAL_KEYS:
                raise ctx.err(kn, f"unknown goal key {key!r}", hint=suggest(key, _GOAL_KEYS))
        if "name" not in self.m:
            raise ctx.err(y, "a goal needs a name")
        self.name_node = self.m["name"][1]
        self.name = ctx.scalar(self.name_node, "a goal name")
        self.abstract = ("abstract" in self.m and
                         ctx.scalar(self.m["abstract"][1], "true/false").lower() == "true")


def _condition(ctx: _Ctx, y: yaml.Node) -> tuple[tuple[bool, str], ...]:
    try:
        return parse_condition(ctx.scalar(y, "a PDDL condition string"))
    except SExprError as err:
        raise ctx.err(y, str(err)) from err


def _build(raw: _Raw, raws: dict[str, _Raw], done: dict[str, Goal], stack: tuple[str, ...]) -> Goal:
    if raw.name in done:
        return done[raw.name]
    ctx, m = raw.ctx, raw.m
    if "extends" in m:
        bn = m["extends"][1]
        base_name = ctx.scalar(bn, "a base goal name")
        if base_name not in raws:
            raise ctx.err(bn, f"unknown base goal {base_name!r}", hint=suggest(base_name, raws))
        if base_name in stack or base_name == raw.name:
            raise ctx.err(bn, f"cyclic extends: {' -> '.join((*stack, raw.name, base_name))}")
        base = _build(raws[base_name], raws, done, (*stack, raw.name))
        if "htn" in m:
            raise ctx.err(m["htn"][0], "a goal with extends edits its base with insert/remove; "
                                       "it cannot also give its own htn")
        htn, cond = base.htn, base.condition
        for ins in ctx.seq(m["insert"][1], "insert") if "insert" in m else []:
            im = ctx.mapping(ins, "an insert")
            if "into" not in im or "nodes" not in im:
                raise ctx.err(ins, "an insert needs 'into' (a node id) and 'nodes'")
            into = ctx.scalar(im["into"][1], "a node id")
            at = ctx.scalar(im["at"][1], "end, start or an index") if "at" in im else "end"
            if at not in ("end", "start") and not at.lstrip("-").isdigit():
                raise ctx.err(im["at"][1], f"expected end, start or an integer, found {at!r}")
            nodes = tuple(_node(ctx, n) for n in ctx.seq(im["nodes"][1], "nodes"))
            if not nodes:
                raise ctx.err(im["nodes"][1], "empty nodes list: expected at least one node")
            new = _insert(htn, into, at, nodes)
            if new is None:
                ids = [n.id for n in htn.walk() if n.id]
                raise ctx.err(im["into"][1], f"base {base_name!r} has no node with id {into!r}",
                              hint=suggest(into, ids))
            htn = new
        for rn in ctx.seq(m["remove"][1], "remove") if "remove" in m else []:
            name = _node(ctx, rn).step
            if name not in htn.steps():
                raise ctx.err(rn, f"cannot remove {name}: base {base_name!r} has no such step",
                              hint=suggest(str(name), list(htn.steps())))
            pruned = _remove(htn, str(name))
            if pruned is None:
                raise ctx.err(rn, "removing this step leaves the goal empty")
            htn = pruned
    else:
        if "htn" not in m:
            raise ctx.err(raw.y, f"goal {raw.name!r} needs an htn (or extends a base)")
        for key in ("insert", "remove", "add_condition"):
            if key in m:
                raise ctx.err(m[key][0], f"{key} is only valid together with extends")
        htn, cond = _node(ctx, m["htn"][1]), ()
    if "condition" in m:
        cond = _condition(ctx, m["condition"][1])
    if "add_condition" in m:
        cond = cond + tuple(c for c in _condition(ctx, m["add_condition"][1]) if c not in cond)
    goal = Goal(raw.name, htn, cond, ctx.loc(raw.name_node))
    done[raw.name] = goal
    return goal


def load_specs(path: Path | str) -> GoalSet:
    """Read every spec file under ``path`` into the domain's (non-abstract) goals."""
    raws: dict[str, _Raw] = {}
    files = spec_files(path)
    for f in files:
        ctx = _Ctx(f)
        try:
            text = f.read_bytes().decode("utf-8")
        except UnicodeDecodeError as err:
            raise CdpInputError(f"expected UTF-8 text, found byte {err.object[err.start]:#04x}",
                                path=f) from err
        try:
            doc = yaml.compose(text, Loader=yaml.SafeLoader)
        except yaml.MarkedYAMLError as err:
            mark = err.problem_mark or err.context_mark
            raise CdpInputError(f"YAML syntax error: {err.problem or err.context}", path=f,
                                line=mark.line + 1 if mark else None,
                                col=mark.column + 1 if mark else None) from err
        except yaml.YAMLError as err:
            raise CdpInputError(f"YAML error: {err}", path=f) from err
        if doc is None:
            raise CdpInputError("empty spec file: expected a mapping with a 'goals' list", path=f)
        top = ctx.mapping(doc, "the spec file")
        if "goals" not in top:
            raise ctx.err(doc, "expected a top-level 'goals' list", hint=suggest("goals", top) and
                          f"found keys {sorted(top)}")
        for g in ctx.seq(top["goals"][1], "goals"):
            raw = _Raw(ctx, g)
            if raw.name in raws:
                prev = raws[raw.name]
                raise ctx.err(raw.name_node, f"duplicate goal name {raw.name!r} (first defined at "
                                             f"{prev.ctx.loc(prev.name_node)})")
            raws[raw.name] = raw
    done: dict[str, Goal] = {}
    goals = [_build(r, raws, done, ()) for r in raws.values()]
    out = tuple(g for g, r in zip(goals, raws.values(), strict=True) if not r.abstract)
    if not out:
        raise CdpInputError("no goals: every goal is abstract or the list is empty", path=path)
    return GoalSet(out, tuple(str(f) for f in files))
