"""Load CC-HTN goal specs from YAML, keeping ``file:line`` for every node.

Format (see ``htn_specs/README.md``)::

    goals:
      - name: Plain Oatmeal
        condition: "(and (cooked pan))"      # optional
        htn: {chain: ["(gather oats)", {clique: [...], id: toppings}]}
      - name: Fruit Oatmeal
        extends: Plain Oatmeal
        insert: [{into: toppings, at: end, nodes: ["(gather strawberries)"]}]

YAML is read into marked nodes by :func:`cdp_symbolic.htn.yamlread.compose` (the safe
loader's parser, no object construction, bounded alias expansion and nesting), so
each node keeps its line; networks nest at most ``model.MAX_DEPTH`` composites.
Variants edit a copy of their base in this order: ``wrap``, ``insert``, ``remove``.
"""

from __future__ import annotations

import re
from pathlib import Path

import yaml

from cdp_symbolic.errors import CdpInputError, Location, line_col_of, suggest
from cdp_symbolic.htn.edits import read_insert, read_remove, read_wrap
from cdp_symbolic.htn.model import Goal, GoalSet
from cdp_symbolic.htn.network import parse_node
from cdp_symbolic.htn.sexpr import SExprError, parse_condition
from cdp_symbolic.htn.yamlread import MAX_SPEC_BYTES, Ctx, compose
from cdp_symbolic.textfile import check_file, read_text

_GOAL_KEYS = {
    "name",
    "abstract",
    "extends",
    "condition",
    "htn",
    "wrap",
    "insert",
    "remove",
    "add_condition",
    "description",
}


def spec_files(path: Path | str) -> list[Path]:
    """The spec files of a file or folder, each checked to be a regular file within
    :data:`MAX_SPEC_BYTES` (so hashing or reading them is bounded)."""
    p = Path(path)
    if p.is_dir():
        files = sorted([*p.glob("*.yaml"), *p.glob("*.yml")])
        if not files:
            raise CdpInputError("expected one or more *.yaml spec files in this folder", path=p)
    elif not p.exists() and not p.is_symlink():
        raise CdpInputError("spec file or folder not found", path=p)
    else:
        files = [p]
    for f in files:
        check_file(f, limit=MAX_SPEC_BYTES, what="spec file")
    return files


def _check_name(ctx: Ctx, node: yaml.Node, name: str) -> None:
    """A goal name must be selectable by ``--goals a,b`` and printable on one line."""
    if not name.strip():
        raise ctx.err(node, "expected a goal name, found an empty one")
    if name != name.strip():
        raise ctx.err(
            node, f"goal name {name!r} starts or ends with a space: expected {name.strip()!r}"
        )
    if "," in name:
        raise ctx.err(
            node,
            f"goal name {name!r} holds a comma: expected a name without one "
            "(--goals separates names with commas)",
        )
    bad = next((c for c in name if not c.isprintable()), None)
    if bad is not None:
        raise ctx.err(node, f"goal name {name!r} holds the control character U+{ord(bad):04X}")


class _Raw:
    def __init__(self, ctx: Ctx, y: yaml.Node) -> None:
        self.ctx, self.y = ctx, y
        self.m = ctx.mapping(y, "a goal")
        for key, (kn, _) in self.m.items():
            if key not in _GOAL_KEYS:
                raise ctx.err(kn, f"unknown goal key {key!r}", hint=suggest(key, _GOAL_KEYS))
        if "name" not in self.m:
            raise ctx.err(y, "a goal needs a name")
        self.name_node = self.m["name"][1]
        self.name = ctx.scalar(self.name_node, "a goal name")
        _check_name(ctx, self.name_node, self.name)
        self.abstract = "abstract" in self.m and ctx.boolean(self.m["abstract"][1], "abstract")

    def base(self, raws: dict[str, _Raw]) -> _Raw | None:
        """The goal this one extends (checked to exist), or None."""
        if "extends" not in self.m:
            return None
        bn = self.m["extends"][1]
        base_name = self.ctx.scalar(bn, "a base goal name")
        if base_name not in raws:
            raise self.ctx.err(
                bn, f"unknown base goal {base_name!r}", hint=suggest(base_name, raws)
            )
        return raws[base_name]


def _condition(
    ctx: Ctx, key: yaml.Node, y: yaml.Node
) -> tuple[tuple[tuple[bool, str], ...], tuple[Location, ...]]:
    """The literals of a ``condition``/``add_condition`` value, each with its atom's
    own ``line:col`` in the file (the key's, where the atom cannot be found there)."""
    try:
        literals = parse_condition(ctx.scalar(y, "a PDDL condition string"))
    except SExprError as err:
        raise ctx.err(y, str(err)) from err
    raw = ctx.text[y.start_mark.index : y.end_mark.index] if ctx.text else ""
    where: list[Location] = []
    cursor = 0
    for _, atom in literals:
        words = atom[1:-1].split()
        pattern = re.compile(r"\(\s*" + r"\s+".join(map(re.escape, words)) + r"\s*\)", re.I)
        hit = pattern.search(raw, cursor)  # the literals come in the text's order
        if hit is None:
            where.append(ctx.loc(key))
            continue
        cursor = hit.end()
        line, col = line_col_of(ctx.text, y.start_mark.index + hit.start())
        where.append(Location(ctx.path, line, col))
    return literals, tuple(where)


def _build(raw: _Raw, done: dict[str, Goal]) -> Goal:
    """The goal of ``raw``; its base, if any, is already in ``done``."""
    ctx, m = raw.ctx, raw.m
    if "extends" in m:
        base_name = ctx.scalar(m["extends"][1], "a base goal name")
        base = done[base_name]
        if "htn" in m:
            raise ctx.err(
                m["htn"][0],
                "a goal with extends edits its base with "
                "wrap/insert/remove; it cannot also give its own htn",
            )
        htn, cond, cond_where = base.htn, base.condition, base.condition_where
        for entry in ctx.seq(m["wrap"][1], "wrap") if "wrap" in m else []:
            htn = read_wrap(ctx, htn, entry)
        for entry in ctx.seq(m["insert"][1], "insert") if "insert" in m else []:
            htn = read_insert(ctx, htn, entry, base_name)
        for rn in ctx.seq(m["remove"][1], "remove") if "remove" in m else []:
            htn = read_remove(ctx, htn, rn, base_name)
    else:
        if "htn" not in m:
            raise ctx.err(raw.y, f"goal {raw.name!r} needs an htn (or extends a base)")
        for key in ("wrap", "insert", "remove", "add_condition"):
            if key in m:
                raise ctx.err(m[key][0], f"{key} is only valid together with extends")
        htn, cond, cond_where = parse_node(ctx, m["htn"][1]), (), ()
    if "condition" in m:
        cond, cond_where = _condition(ctx, *m["condition"])
    if "add_condition" in m:
        added = [
            (c, w)
            for c, w in zip(*_condition(ctx, *m["add_condition"]), strict=True)
            if c not in cond
        ]
        cond = cond + tuple(c for c, _ in added)
        cond_where = cond_where + tuple(w for _, w in added)
    return Goal(raw.name, htn, cond, ctx.loc(raw.name_node), cond_where)


def _build_all(raws: dict[str, _Raw]) -> dict[str, Goal]:
    """Every goal, bases before their variants (a loop, so extends chains of any length)."""
    done: dict[str, Goal] = {}
    for raw in raws.values():
        todo: list[_Raw] = []  # raw, its base, the base's base, ... up to a built one
        cur: _Raw | None = raw
        while cur is not None and cur.name not in done:
            todo.append(cur)
            nxt = cur.base(raws)
            if nxt is not None and nxt in todo:
                names = " -> ".join((*(r.name for r in todo), nxt.name))
                raise cur.ctx.err(cur.m["extends"][1], f"cyclic extends: {names}")
            cur = nxt
        for r in reversed(todo):
            done[r.name] = _build(r, done)
    return done


def load_specs(path: Path | str) -> GoalSet:
    """Read every spec file under ``path`` into the domain's (non-abstract) goals."""
    raws: dict[str, _Raw] = {}
    files = spec_files(path)
    for f in files:
        text = read_text(f, limit=MAX_SPEC_BYTES, what="spec file")
        ctx = Ctx(f, text)
        doc = compose(text, f)
        if doc is None:
            raise CdpInputError("empty spec file: expected a mapping with a 'goals' list", path=f)
        top = ctx.mapping(doc, "the spec file")
        if "goals" not in top:
            raise ctx.err(
                doc,
                "expected a top-level 'goals' list",
                hint=suggest("goals", top) and f"found keys {sorted(top)}",
            )
        for g in ctx.seq(top["goals"][1], "goals"):
            raw = _Raw(ctx, g)
            if raw.name in raws:
                prev = raws[raw.name]
                raise ctx.err(
                    raw.name_node,
                    f"duplicate goal name {raw.name!r} (first defined at "
                    f"{prev.ctx.loc(prev.name_node)})",
                )
            raws[raw.name] = raw
    done = _build_all(raws)
    out = tuple(done[name] for name, r in raws.items() if not r.abstract)
    if not out:
        raise CdpInputError("no goals: every goal is abstract or the list is empty", path=path)
    return GoalSet(out, tuple(str(f) for f in files))
