"""Study files for ``cdp sweep``: domains, a factorial grid, trials and a seed.

A study is YAML, read with the spec loader's bounded composer (alias expansion and
nesting have limits), so that every error names ``path:line:col``::

    seed: 0
    trials: 3
    domains:                      # paths are relative to the study file
      - ../domains/kitchen
      - {path: ../domains/furniture, goals: [Chair, Stool]}   # optional specs, goals
    goals: [...]                  # optional, for every domain (a domain's own wins)
    grid:                         # one block, or a list of blocks (their union)
      method: [cdp, igm]          # or `all`: every method in the registry, in its order
      informativeness: [similarity, change]
      epsilon: [0, 0.05]          # a scalar is a one-value list
    exclude:                      # optional: drop cells that match every key of an entry
      - {method: igm, informativeness: change}

The grid's factors are ``method`` and every field of :class:`EvalOptions`, read from
``dataclasses.fields`` so that a new option is a new factor without code here. A
factor a block leaves out takes its default. Cells come in a canonical order: domains
as listed, then blocks, then the Cartesian product with ``method`` slowest and the
options in field order, values as listed; a cell listed twice is run once.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import yaml

from cdp_symbolic.errors import CdpInputError, suggest
from cdp_symbolic.evaluation.options import EvalOptions
from cdp_symbolic.htn.yamlread import MAX_SPEC_BYTES, compose
from cdp_symbolic.textfile import read_text

TOP_KEYS = ("description", "seed", "trials", "domains", "goals", "grid", "exclude")
DOMAIN_KEYS = ("path", "specs", "goals")
ALL_METHODS = "all"


def option_names() -> tuple[str, ...]:
    return tuple(f.name for f in fields(EvalOptions))


def factor_names() -> tuple[str, ...]:
    """The grid's factors, in canonical order (also the runs table's columns)."""
    return ("method", *option_names())


@dataclass(frozen=True, slots=True)
class Cell:
    """One configuration: a domain, a method and the options it runs under."""

    domain: str
    method: str
    options: EvalOptions

    def factors(self) -> dict[str, Any]:
        """Every factor, each option included even at its default (a runs-table column
        each; ``EvalOptions.to_json`` leaves some defaults out)."""
        shown = self.options.to_json()
        every = {
            f.name: shown.get(f.name, _plain(getattr(self.options, f.name)))
            for f in fields(EvalOptions)
        }
        return {"domain": self.domain, "method": self.method, **every}


def _plain(value: Any) -> Any:
    from enum import Enum

    return value.value if isinstance(value, Enum) else value


@dataclass(frozen=True, slots=True)
class DomainRef:
    path: Path
    specs: Path | None
    goals: tuple[tuple[str, str], ...] | None  # (name, "path:line:col") for located errors
    where: str


@dataclass(frozen=True, slots=True)
class Study:
    path: Path
    text: str
    description: str
    seed: int
    trials: int
    domains: tuple[DomainRef, ...]
    configs: tuple[tuple[str, EvalOptions], ...]  # (method, options) in canonical order
    notices: tuple[str, ...] = ()  # e.g. an old method alias, for the CLI to show

    def cells(self, domain_names: list[str]) -> list[Cell]:
        return [Cell(d, m, o) for d in domain_names for m, o in self.configs]


class _Reader:
    """Typed access to composed YAML nodes; every error carries the node's mark."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._construct = yaml.SafeLoader("")
        self.notices: list[str] = []

    def where(self, node: yaml.Node) -> str:
        return f"{self.path}:{node.start_mark.line + 1}:{node.start_mark.column + 1}"

    def err(self, node: yaml.Node, msg: str, hint: str | None = None) -> CdpInputError:
        return CdpInputError(
            msg,
            path=self.path,
            line=node.start_mark.line + 1,
            col=node.start_mark.column + 1,
            hint=hint,
        )

    def mapping(
        self, node: yaml.Node, what: str, known: tuple[str, ...]
    ) -> dict[str, tuple[yaml.Node, yaml.Node]]:
        if not isinstance(node, yaml.MappingNode):
            raise self.err(node, f"expected a mapping for {what}, found {_kind(node)}")
        out: dict[str, tuple[yaml.Node, yaml.Node]] = {}
        for k, v in node.value:
            key = str(self.value(k, "a key")).replace("-", "_")
            if key in out:
                raise self.err(k, f"duplicate key {key!r} in {what}")
            if key not in known:
                raise self.err(
                    k,
                    f"unknown key {key!r} in {what}; expected one of {', '.join(known)}",
                    hint=suggest(key, known),
                )
            out[key] = (k, v)
        return out

    def value(self, node: yaml.Node, what: str) -> Any:
        if not isinstance(node, yaml.ScalarNode):
            raise self.err(node, f"expected {what}, found {_kind(node)}")
        return self._construct.construct_object(node)

    def values(self, node: yaml.Node, what: str) -> list[tuple[yaml.Node, Any]]:
        """A list of scalars (a lone scalar is a one-value list), none repeated."""
        items = node.value if isinstance(node, yaml.SequenceNode) else [node]
        if not items:
            raise self.err(node, f"empty list for {what}")
        out = [(n, self.value(n, f"a value of {what}")) for n in items]
        seen: set[str] = set()
        for n, v in out:
            if repr(v) in seen:
                raise self.err(n, f"{what}: value {v!r} is listed twice")
            seen.add(repr(v))
        return out

    def integer(self, node: yaml.Node, what: str, low: int) -> int:
        v = self.value(node, what)
        if isinstance(v, bool) or not isinstance(v, int) or v < low:
            raise self.err(node, f"expected {what} to be an integer >= {low}, found {v!r}")
        return v


def _kind(node: yaml.Node) -> str:
    if isinstance(node, yaml.ScalarNode):
        return f"the scalar {node.value!r}"
    return "a list" if isinstance(node, yaml.SequenceNode) else "a mapping"


def load_study(path: Path | str) -> Study:
    """Parse and check a study file (domains are checked when loaded, see ``sweep``)."""
    path = Path(path)
    text = read_text(path, limit=MAX_SPEC_BYTES, what="study file")  # regular, bounded
    doc = compose(text, path)  # bounded: aliases and nesting have limits, no recursion
    if doc is None:
        raise CdpInputError(
            "empty study file: expected a mapping with 'domains' and 'grid'", path=path
        )
    r = _Reader(path)
    top = r.mapping(doc, "the study", TOP_KEYS)
    for key in ("domains", "grid", "trials", "seed"):
        if key not in top:
            raise r.err(doc, f"the study needs a top-level {key!r}")
    goals = _goal_list(r, top["goals"][1]) if "goals" in top else None
    domains = _domains(r, top["domains"][1], path.parent, goals)
    configs = _grid(r, top["grid"][1])
    if "exclude" in top:
        configs = _exclude(r, top["exclude"][1], configs)
    description = (
        str(r.value(top["description"][1], "a description")) if "description" in top else ""
    )
    return Study(
        path,
        text,
        description,
        r.integer(top["seed"][1], "seed", 0),
        r.integer(top["trials"][1], "trials", 1),
        domains,
        tuple(configs),
        tuple(dict.fromkeys(r.notices)),
    )


def _goal_list(r: _Reader, node: yaml.Node) -> tuple[tuple[str, str], ...]:
    pairs = r.values(node, "goals")
    for n, v in pairs:
        if v is None or not str(v).strip():
            found = _kind(n) if str(v if v is not None else "") else "nothing"
            raise r.err(n, f"goals: expected a goal name, found {found}")
    return tuple((str(v), r.where(n)) for n, v in pairs)


def _domains(
    r: _Reader, node: yaml.Node, base: Path, goals: tuple[tuple[str, str], ...] | None
) -> tuple[DomainRef, ...]:
    if not isinstance(node, yaml.SequenceNode) or not node.value:
        raise r.err(node, "expected 'domains' to be a non-empty list of domain folders")
    out: list[DomainRef] = []
    for item in node.value:
        if isinstance(item, yaml.ScalarNode):
            out.append(
                DomainRef(base / str(r.value(item, "a domain folder")), None, goals, r.where(item))
            )
            _once(r, item, out)
            continue
        m = r.mapping(item, "a domain", DOMAIN_KEYS)
        if "path" not in m:
            raise r.err(item, "a domain mapping needs 'path'")
        specs = base / str(r.value(m["specs"][1], "a specs path")) if "specs" in m else None
        own = _goal_list(r, m["goals"][1]) if "goals" in m else goals
        out.append(
            DomainRef(
                base / str(r.value(m["path"][1], "a domain folder")),
                specs,
                own,
                r.where(m["path"][1]),
            )
        )
        _once(r, m["path"][1], out)
    return tuple(out)


def _once(r: _Reader, node: yaml.Node, refs: list[DomainRef]) -> None:
    """Refuse the last domain of ``refs`` when an earlier one names the same folder."""
    last = refs[-1]
    for ref in refs[:-1]:
        if ref.path.resolve() == last.path.resolve():
            raise r.err(
                node,
                f"domains: {str(r.value(node, 'a domain folder'))!r} is listed "
                f"twice (first at {ref.where})",
            )


def _methods(r: _Reader, node: yaml.Node) -> list[str]:
    """Registry names; an old alias is read as the method it now names."""
    from cdp_symbolic.baselines import registry

    known = list(registry.METHODS)
    aliases: dict[str, str] = getattr(registry, "ALIASES", {})
    pairs = r.values(node, "method")
    if len(pairs) == 1 and pairs[0][1] == ALL_METHODS:
        return known
    out: list[str] = []
    given: list[str] = []
    for n, v in pairs:
        name = aliases.get(str(v), str(v))
        if name != str(v):
            r.notices.append(f"{r.where(n)}: note: method {v!r} is now called {name!r}")
        if name not in known:
            raise r.err(
                n,
                f"unknown method {v!r}; expected one of {', '.join(known)} or {ALL_METHODS!r}",
                hint=suggest(str(v), [*known, *aliases]),
            )
        if name in out:
            first = given[out.index(name)]
            raise r.err(n, f"method {v!r} is listed twice (first as {first!r}: the same method)")
        out.append(name)
        given.append(str(v))
    return out


def _option_value(r: _Reader, name: str, node: yaml.Node, value: Any) -> Any:
    """The canonical (``to_json``) form of one option value, checked by EvalOptions."""
    try:
        return EvalOptions.from_mapping({name: value}).to_json()[name]
    except CdpInputError as err:
        raise r.err(node, err.message, err.hint) from err


def _levels(r: _Reader, node: yaml.Node, what: str) -> dict[str, list[tuple[yaml.Node, Any]]]:
    """A block's (or an exclude entry's) factors -> canonical values with their nodes."""
    m = r.mapping(node, what, factor_names())
    out: dict[str, list[tuple[yaml.Node, Any]]] = {}
    for key, (_, vnode) in m.items():
        if key == "method":
            names = _methods(r, vnode)
            out[key] = [(vnode, n) for n in names]
        else:
            out[key] = [(n, _option_value(r, key, n, v)) for n, v in r.values(vnode, key)]
            canon = [repr(v) for _, v in out[key]]
            if len(set(canon)) != len(canon):
                raise r.err(vnode, f"{key}: two values mean the same thing")
    return out


def _grid(r: _Reader, node: yaml.Node) -> list[tuple[str, EvalOptions]]:
    blocks = node.value if isinstance(node, yaml.SequenceNode) else [node]
    if not blocks:
        raise r.err(node, "empty grid: expected a mapping of factors, or a list of them")
    configs: dict[tuple[str, EvalOptions], None] = {}  # ordered set
    for block in blocks:
        levels = _levels(r, block, "a grid block")
        if "method" not in levels:
            raise r.err(block, "a grid block needs 'method' (a list, or 'all')")
        names = [n for n in option_names() if n in levels]
        for _, method in levels["method"]:
            for combo in itertools.product(*[[v for _, v in levels[n]] for n in names]):
                try:
                    opts = EvalOptions.from_mapping(dict(zip(names, combo, strict=True)))
                except CdpInputError as err:
                    raise r.err(block, err.message, err.hint) from err
                configs.setdefault((method, opts), None)
    return list(configs)


def _exclude(
    r: _Reader, node: yaml.Node, configs: list[tuple[str, EvalOptions]]
) -> list[tuple[str, EvalOptions]]:
    if not isinstance(node, yaml.SequenceNode):
        raise r.err(node, f"expected 'exclude' to be a list of mappings, found {_kind(node)}")
    keep = list(configs)
    for entry in node.value:
        levels = _levels(r, entry, "an exclude entry")
        if not levels:
            raise r.err(entry, "an empty exclude entry would drop every cell")

        def hit(cfg: tuple[str, EvalOptions], levels: dict = levels) -> bool:
            vals = {"method": cfg[0], **cfg[1].to_json()}
            return all(vals[k] in [v for _, v in vs] for k, vs in levels.items())

        if not any(hit(c) for c in configs):
            raise r.err(entry, "this exclude entry matches no cell of the grid")
        keep = [c for c in keep if not hit(c)]
    if not keep:
        raise r.err(node, "the exclude entries drop every cell of the grid")
    return keep
