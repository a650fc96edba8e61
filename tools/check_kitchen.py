#!/usr/bin/env python3
"""Self-check of a task domain's CC-HTN specs against its PDDL (standalone).

Usage::

    python tools/check_kitchen.py                      # the kitchen, expects 30 goals
    python tools/check_kitchen.py --domain furniture
    python tools/check_kitchen.py --all                # every domains/<name>/ with specs

It reads ``domains/<name>/domain.pddl`` + ``problem.pddl`` and the specs
``htn_specs/<name>/*.yaml`` (or ``htn_specs/<name>.yaml``) in the format documented
in ``htn_specs/README.md``, and checks, for every non-abstract goal:

1. **Spec well-formedness**: keys, node kinds, non-empty composites, unique names
   and ids, each step at most once per goal, ``extends``/``insert``/``remove``
   resolve; every step names an existing ground action for *every* agent.
2. **Static proof** (covers all linearizations, not just samples):

   * *monotone domain*: no ground action deletes an atom that another step needs,
     or adds an atom that another step forbids; so a step, once applicable, stays
     applicable until it is done, and a wrong step can never cause a dead end;
   * *order*: every positive precondition of every step (whoever does it) holds
     initially or is added by a step that precedes it in every linearization;
   * *condition*: every atom of the goal condition holds initially or is added by a
     step of every linearization.

3. **Sampled replay**: ``--samples`` uniformly random linearizations (exact
   uniform sampling over the policy bank), each step done by a random agent,
   replayed on a set-semantics simulator built from unified-planning's grounder:
   every step applicable, the end state satisfies the condition. A few of them are
   replayed again on unified-planning's ``SequentialSimulator`` as a cross-check.
4. **Wrong-step trials**: turn-based episodes (human first) in which the human
   follows a random linearization and the robot, on its turns, does a random
   applicable *wrong* (non-recipe) step, an applicable recipe step early, or the
   next recipe step; the human's remaining steps must stay executable and the end
   state satisfy the condition.
5. **pddlgym**: ``PDDLEnv`` loads the domain; one linearization and one
   wrong-step episode per goal are replayed on it, and its set of valid actions and
   its state are compared with the simulator's at every step.

It prints each goal's step count and policy-bank size ``|P_g|``, the mean length,
and the number of ground actions, and exits with status 1 if any check fails.
"""

from __future__ import annotations

import argparse
import copy
import math
import random
import re
import shutil
import sys
import tempfile
import warnings
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

REPO = Path(__file__).resolve().parents[1]
EXPECTED_GOALS = {"kitchen": 30}

# ---------------------------------------------------------------------------
# Errors
# ---------------------------------------------------------------------------


class SpecError(Exception):
    """A spec file is malformed; the message says which file and goal."""


def _where(path: Path, goal: str | None) -> str:
    rel = path.relative_to(REPO) if path.is_relative_to(REPO) else path
    return f"{rel}: goal {goal!r}" if goal else str(rel)


# ---------------------------------------------------------------------------
# CC-HTN nodes
# ---------------------------------------------------------------------------

COMPOSITE_KINDS = ("chain", "clique", "choice")
_STEP_RE = re.compile(r"^\(\s*([^\s()]+)((?:\s+[^\s()]+)*)\s*\)$")


def normalize_step(text: str) -> str:
    """``"( pour  Yogurt blender)"`` -> ``"(pour yogurt blender)"``."""
    m = _STEP_RE.match(text.strip())
    if not m:
        raise ValueError(f"step {text!r} is not of the form '(action arg ...)'")
    return "(" + " ".join([m.group(1)] + m.group(2).split()).lower() + ")"


@dataclass
class Node:
    """A CC-HTN node: a primitive ``step`` or a chain/clique/choice composite."""

    kind: str
    step: str | None = None
    children: list[Node] = field(default_factory=list)
    id: str | None = None
    interleave: bool = True

    # -- structure -----------------------------------------------------------
    def steps(self) -> Iterator[str]:
        """Every step of the subtree (all choice alternatives included)."""
        if self.kind == "step":
            yield self.step  # type: ignore[misc]
        for c in self.children:
            yield from c.steps()

    def walk(self) -> Iterator[Node]:
        yield self
        for c in self.children:
            yield from c.walk()

    def choice_free_variants(self) -> Iterator[Node]:
        """Every way of resolving the choice nodes: choice-free copies of the tree."""
        if self.kind == "step":
            yield self
            return
        if self.kind == "choice":
            for c in self.children:
                yield from c.choice_free_variants()
            return

        def rec(i: int) -> Iterator[list[Node]]:
            if i == len(self.children):
                yield []
                return
            for head in self.children[i].choice_free_variants():
                for tail in rec(i + 1):
                    yield [head, *tail]

        for kids in rec(0):
            yield Node(self.kind, children=kids, id=self.id, interleave=self.interleave)

    # -- counting / sampling -------------------------------------------------
    def count(self) -> int:
        """|P| of the subtree: the exact number of its linearizations."""
        if self.kind == "step":
            return 1
        counts = [c.count() for c in self.children]
        if self.kind == "choice":
            return sum(counts)
        prod = math.prod(counts)
        if self.kind == "chain":
            return prod
        if not self.interleave:
            return math.factorial(len(self.children)) * prod
        # interleaving clique of choice-free children: multinomial * product;
        # with choices inside, sum over the children's length profiles.
        return _interleave_count(self.children)

    def lengths(self) -> dict[int, int]:
        """length -> number of linearizations of that length."""
        if self.kind == "step":
            return {1: 1}
        if self.kind == "choice":
            out: dict[int, int] = {}
            for c in self.children:
                for n, k in c.lengths().items():
                    out[n] = out.get(n, 0) + k
            return out
        acc: dict[tuple[int, ...], int] = {(): 1}
        for c in self.children:
            nxt: dict[tuple[int, ...], int] = {}
            for prof, k in acc.items():
                for n, m in c.lengths().items():
                    key = (*prof, n)
                    nxt[key] = nxt.get(key, 0) + k * m
            acc = nxt
        out = {}
        for prof, k in acc.items():
            total = sum(prof)
            if self.kind == "chain":
                mult = 1
            elif not self.interleave:
                mult = math.factorial(len(prof))
            else:
                mult = _multinomial(prof)
            out[total] = out.get(total, 0) + k * mult
        return out

    def sample(self, rng: random.Random) -> list[str]:
        """A linearization drawn uniformly from the subtree's policy bank."""
        if self.kind == "step":
            return [self.step]  # type: ignore[list-item]
        if self.kind == "choice":
            weights = [c.count() for c in self.children]
            (child,) = rng.choices(self.children, weights=weights)
            return child.sample(rng)
        if (
            self.kind == "clique"
            and self.interleave
            and any(s.kind == "choice" for c in self.children for s in c.walk())
        ):
            # lengths vary: pick the length profile with the right weight first
            return self._sample_interleave_with_choices(rng)
        parts = [c.sample(rng) for c in self.children]
        if self.kind == "chain":
            return [s for p in parts for s in p]
        if not self.interleave:
            rng.shuffle(parts)
            return [s for p in parts for s in p]
        labels = [i for i, p in enumerate(parts) for _ in p]
        rng.shuffle(labels)  # uniform over multiset permutations = uniform merge
        its = [iter(p) for p in parts]
        return [next(its[i]) for i in labels]

    def _sample_interleave_with_choices(self, rng: random.Random) -> list[str]:
        # Uniform: a child's sequence of length n is weighted by the number of
        # merges it takes part in, which depends on n; rejection-free via weights
        # on complete length profiles.
        profiles: dict[tuple[int, ...], int] = {(): 1}
        for c in self.children:
            nxt: dict[tuple[int, ...], int] = {}
            for prof, k in profiles.items():
                for n, m in c.lengths().items():
                    nxt[(*prof, n)] = nxt.get((*prof, n), 0) + k * m
            profiles = nxt
        keys = list(profiles)
        (prof,) = rng.choices(keys, weights=[profiles[p] * _multinomial(p) for p in keys])
        parts = [c._sample_of_length(n, rng) for c, n in zip(self.children, prof, strict=True)]
        labels = [i for i, p in enumerate(parts) for _ in p]
        rng.shuffle(labels)
        its = [iter(p) for p in parts]
        return [next(its[i]) for i in labels]

    def _sample_of_length(self, n: int, rng: random.Random) -> list[str]:
        for _ in range(10_000):  # rejection sampling; lengths differ rarely
            seq = self.sample(rng)
            if len(seq) == n:
                return seq
        raise RuntimeError("could not sample a linearization of the requested length")


def _multinomial(parts: Iterable[int]) -> int:
    parts = list(parts)
    out = math.factorial(sum(parts))
    for p in parts:
        out //= math.factorial(p)
    return out


def _interleave_count(children: list[Node]) -> int:
    acc: dict[tuple[int, ...], int] = {(): 1}
    for c in children:
        nxt: dict[tuple[int, ...], int] = {}
        for prof, k in acc.items():
            for n, m in c.lengths().items():
                nxt[(*prof, n)] = nxt.get((*prof, n), 0) + k * m
        acc = nxt
    return sum(k * _multinomial(prof) for prof, k in acc.items())


def parse_node(raw: Any, where: str) -> Node:
    """Turn the YAML form of a node into a :class:`Node` (see htn_specs/README.md)."""
    if isinstance(raw, str):
        try:
            return Node("step", step=normalize_step(raw))
        except ValueError as e:
            raise SpecError(f"{where}: {e}") from None
    if not isinstance(raw, dict):
        raise SpecError(f"{where}: a node must be a step string or a mapping, got {raw!r}")
    kinds = [k for k in COMPOSITE_KINDS if k in raw]
    if len(kinds) != 1:
        raise SpecError(f"{where}: a node needs exactly one of chain/clique/choice: {raw!r}")
    kind = kinds[0]
    allowed = {kind, "id"} | ({"interleave"} if kind == "clique" else set())
    extra = set(raw) - allowed
    if extra:
        raise SpecError(f"{where}: unknown key(s) {sorted(extra)} in a {kind} node")
    kids = raw[kind]
    if not isinstance(kids, list) or not kids:
        raise SpecError(f"{where}: a {kind} needs a non-empty list of children")
    nid = raw.get("id")
    if nid is not None and not isinstance(nid, str):
        raise SpecError(f"{where}: id must be a string, got {nid!r}")
    inter = raw.get("interleave", True)
    if not isinstance(inter, bool):
        raise SpecError(f"{where}: interleave must be true or false, got {inter!r}")
    sub = f"{where} > {kind}" + (f"[{nid}]" if nid else "")
    return Node(kind, children=[parse_node(k, sub) for k in kids], id=nid, interleave=inter)


# ---------------------------------------------------------------------------
# Goal conditions
# ---------------------------------------------------------------------------

Literal = tuple[bool, str]  # (positive?, "(pred a b)")


def parse_condition(text: str, where: str) -> list[Literal]:
    """A ground conjunction ``(and (p a) (not (q b)) ...)`` or a single literal."""
    toks = re.findall(r"\(|\)|[^\s()]+", text.lower())
    pos = 0

    def expr() -> Any:
        nonlocal pos
        if pos >= len(toks):
            raise SpecError(f"{where}: condition ends early: {text!r}")
        t = toks[pos]
        pos += 1
        if t != "(":
            if t == ")":
                raise SpecError(f"{where}: unbalanced ')' in condition {text!r}")
            return t
        out = []
        while pos < len(toks) and toks[pos] != ")":
            out.append(expr())
        if pos >= len(toks):
            raise SpecError(f"{where}: unbalanced '(' in condition {text!r}")
        pos += 1
        return out

    tree = expr()
    if pos != len(toks):
        raise SpecError(f"{where}: trailing text after condition {text!r}")

    def literal(e: Any) -> Literal:
        if isinstance(e, list) and e and e[0] == "not":
            if len(e) != 2:
                raise SpecError(f"{where}: (not ...) takes one atom: {text!r}")
            return (False, atom(e[1]))
        return (True, atom(e))

    def atom(e: Any) -> str:
        if (
            isinstance(e, list)
            and e
            and e[0] in ("and", "or", "not", "forall", "exists", "imply", "when", "=")
        ):
            raise SpecError(f"{where}: only a conjunction of literals is allowed: {text!r}")
        if not isinstance(e, list) or not e or not all(isinstance(x, str) for x in e):
            raise SpecError(f"{where}: expected a ground atom, got {e!r} in {text!r}")
        return "(" + " ".join(e) + ")"

    if isinstance(tree, list) and tree and tree[0] == "and":
        return [literal(e) for e in tree[1:]]
    return [literal(tree)]


# ---------------------------------------------------------------------------
# Spec files -> goals
# ---------------------------------------------------------------------------

GOAL_KEYS = {"name", "abstract", "extends", "condition", "htn", "insert", "remove", "add_condition"}
INSERT_KEYS = {"into", "at", "nodes"}


@dataclass
class Goal:
    name: str
    path: Path
    abstract: bool
    root: Node
    condition: list[Literal]

    def steps(self) -> list[str]:
        return list(self.root.steps())


def spec_files(domain: str) -> list[Path]:
    folder = REPO / "htn_specs" / domain
    files = sorted(folder.glob("*.yaml")) + sorted(folder.glob("*.yml"))
    single = REPO / "htn_specs" / f"{domain}.yaml"
    if single.exists():
        files.append(single)
    return files


def load_goals(files: list[Path]) -> dict[str, Goal]:
    """Read every spec file of a domain and resolve extends/insert/remove."""
    raw: dict[str, tuple[Path, dict]] = {}
    for path in files:
        data = yaml.safe_load(path.read_text())
        if not isinstance(data, dict) or set(data) != {"goals"}:
            raise SpecError(f"{_where(path, None)}: top level must be a mapping with 'goals:'")
        if not isinstance(data["goals"], list) or not data["goals"]:
            raise SpecError(f"{_where(path, None)}: 'goals' must be a non-empty list")
        for entry in data["goals"]:
            if not isinstance(entry, dict) or not isinstance(entry.get("name"), str):
                raise SpecError(f"{_where(path, None)}: every goal needs a string 'name'")
            name = entry["name"]
            extra = set(entry) - GOAL_KEYS
            if extra:
                raise SpecError(f"{_where(path, name)}: unknown key(s) {sorted(extra)}")
            if name in raw:
                raise SpecError(
                    f"{_where(path, name)}: name already used in {_where(raw[name][0], None)}"
                )
            raw[name] = (path, entry)

    resolved: dict[str, Goal] = {}

    def resolve(name: str, stack: tuple[str, ...]) -> Goal:
        if name in resolved:
            return resolved[name]
        path, e = raw[name]
        w = _where(path, name)
        if "extends" in e:
            base_name = e["extends"]
            if base_name not in raw:
                raise SpecError(f"{w}: extends unknown goal {base_name!r}")
            if base_name in stack:
                raise SpecError(f"{w}: extends cycle {' -> '.join((*stack, base_name))}")
            if "htn" in e:
                raise SpecError(f"{w}: give either 'htn' or 'extends', not both")
            base = resolve(base_name, (*stack, name))
            root = copy.deepcopy(base.root)
            condition = list(base.condition)
            if "condition" in e:  # an explicit condition replaces the inherited one
                condition = parse_condition(e["condition"], w)
            for k, ins in enumerate(e.get("insert") or []):
                apply_insert(root, ins, f"{w}: insert[{k}]")
            removes = e.get("remove") or []
            if not isinstance(removes, list):
                raise SpecError(f"{w}: 'remove' must be a list of steps")
            for r in removes:
                apply_remove(root, r, w)
        else:
            for k in ("insert", "remove", "add_condition"):
                if k in e:
                    raise SpecError(f"{w}: '{k}' is only allowed together with 'extends'")
            if "htn" not in e:
                raise SpecError(f"{w}: needs 'htn' (or 'extends')")
            root = parse_node(e["htn"], f"{w}: htn")
            condition = parse_condition(e["condition"], w) if "condition" in e else []
        if "add_condition" in e:
            condition = condition + [
                lit for lit in parse_condition(e["add_condition"], w) if lit not in condition
            ]
        abstract = e.get("abstract", False)
        if not isinstance(abstract, bool):
            raise SpecError(f"{w}: abstract must be true or false")
        validate_tree(root, w)
        goal = Goal(name, path, abstract, root, condition)
        resolved[name] = goal
        return goal

    for name in raw:
        resolve(name, ())
    return resolved


def apply_insert(root: Node, ins: Any, w: str) -> None:
    if not isinstance(ins, dict) or "into" not in ins or "nodes" not in ins:
        raise SpecError(f"{w}: needs 'into' and 'nodes'")
    extra = set(ins) - INSERT_KEYS
    if extra:
        raise SpecError(f"{w}: unknown key(s) {sorted(extra)}")
    targets = [n for n in root.walk() if n.id == ins["into"]]
    if not targets:
        raise SpecError(f"{w}: no node with id {ins['into']!r} in the base")
    target = targets[0]
    if target.kind == "step":
        raise SpecError(f"{w}: {ins['into']!r} is a step, not a composite")
    if not isinstance(ins["nodes"], list) or not ins["nodes"]:
        raise SpecError(f"{w}: 'nodes' must be a non-empty list")
    new = [parse_node(n, f"{w} > nodes") for n in ins["nodes"]]
    at = ins.get("at", "end")
    if at == "end":
        idx = len(target.children)
    elif at == "start":
        idx = 0
    elif isinstance(at, int) and not isinstance(at, bool) and 0 <= at <= len(target.children):
        idx = at
    else:
        raise SpecError(
            f"{w}: 'at' must be end, start or an index in 0..{len(target.children)}, got {at!r}"
        )
    target.children[idx:idx] = new


def apply_remove(root: Node, step: Any, w: str) -> None:
    if not isinstance(step, str):
        raise SpecError(f"{w}: remove entries are step strings, got {step!r}")
    try:
        s = normalize_step(step)
    except ValueError as e:
        raise SpecError(f"{w}: remove: {e}") from None
    for node in root.walk():
        for i, c in enumerate(node.children):
            if c.kind == "step" and c.step == s:
                del node.children[i]
                if not node.children:
                    raise SpecError(f"{w}: removing {s} leaves an empty {node.kind}")
                return
    raise SpecError(f"{w}: remove: {s} is not a step of the base")


def validate_tree(root: Node, w: str) -> None:
    ids = [n.id for n in root.walk() if n.id is not None]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise SpecError(f"{w}: duplicate node id(s) {dup}")
    steps = list(root.steps())
    dup = sorted({s for s in steps if steps.count(s) > 1})
    if dup:
        raise SpecError(f"{w}: step(s) occur more than once: {dup}")
    for n in root.walk():
        if n.kind != "step" and not n.children:
            raise SpecError(f"{w}: empty {n.kind}")


# ---------------------------------------------------------------------------
# Grounded PDDL model (unified-planning) and a set-semantics simulator
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class GroundAction:
    name: str  # "(pour yogurt blender robot)"
    step: str  # "(pour yogurt blender)"
    agent: str
    pre_pos: frozenset[str]
    pre_neg: frozenset[str]
    add: frozenset[str]
    dele: frozenset[str]

    def applicable(self, state: frozenset[str] | set[str]) -> bool:
        return self.pre_pos <= state and not (self.pre_neg & state)

    def apply(self, state: frozenset[str]) -> frozenset[str]:
        return (state - self.dele) | self.add


def _atom(fnode: Any) -> str:
    return "(" + " ".join([fnode.fluent().name, *(str(a) for a in fnode.args)]).lower() + ")"


@dataclass
class Model:
    domain: str
    problem: Any  # unified_planning Problem
    agents: list[str]
    init: frozenset[str]
    actions: list[GroundAction]
    by_step: dict[str, dict[str, GroundAction]]
    lifted_count: int  # full typed cross product (what pddlgym grounds)
    schemas: dict[str, list[tuple[str, Any]]]  # action -> [(param, type)] (agent dropped)

    @staticmethod
    def load(domain_file: Path, problem_file: Path) -> Model:
        import unified_planning.shortcuts as ups
        from unified_planning.engines import CompilationKind
        from unified_planning.io import PDDLReader
        from unified_planning.plans import ActionInstance

        ups.get_environment().credits_stream = None
        problem = PDDLReader().parse_problem(str(domain_file), str(problem_file))
        agent_types = [t for t in problem.user_types if t.name == "agent"]
        if not agent_types:
            raise SpecError(f"{domain_file}: no type 'agent'")
        agent_t = agent_types[0]

        def is_agent_type(t: Any) -> bool:
            while t is not None:
                if t == agent_t:
                    return True
                t = t.father
            return False

        schemas: dict[str, list[tuple[str, Any]]] = {}
        lifted = 0
        for a in problem.actions:
            ag = [i for i, p in enumerate(a.parameters) if is_agent_type(p.type)]
            if len(ag) != 1:
                raise SpecError(
                    f"{domain_file}: action {a.name} must have exactly one "
                    f"parameter of type agent, has {len(ag)}"
                )
            if ag[0] != len(a.parameters) - 1:
                print(f"  WARNING: {a.name}: the agent parameter is not the last one")
            schemas[a.name] = [(p.name, p.type) for p in a.parameters if not is_agent_type(p.type)]
            lifted += math.prod(len(list(problem.objects(p.type))) for p in a.parameters)

        with ups.Compiler(
            name="up_grounder", compilation_kind=CompilationKind.GROUNDING
        ) as grounder:
            res = grounder.compile(problem, CompilationKind.GROUNDING)
        actions: list[GroundAction] = []
        for ga in res.problem.actions:
            lifted_ai = res.map_back_action_instance(ActionInstance(ga))
            params = [str(x) for x in lifted_ai.actual_parameters]
            la = lifted_ai.action
            ag_idx = [i for i, p in enumerate(la.parameters) if is_agent_type(p.type)][0]
            agent = params[ag_idx]
            rest = [x for i, x in enumerate(params) if i != ag_idx]
            pos: set[str] = set()
            neg: set[str] = set()
            todo = list(ga.preconditions)
            while todo:
                c = todo.pop()
                if c.is_and():
                    todo.extend(c.args)
                elif c.is_not() and c.arg(0).is_fluent_exp():
                    neg.add(_atom(c.arg(0)))
                elif c.is_fluent_exp():
                    pos.add(_atom(c))
                elif c.is_true():
                    continue
                else:
                    raise SpecError(f"{domain_file}: unsupported precondition {c} in {ga.name}")
            add: set[str] = set()
            dele: set[str] = set()
            for eff in ga.effects:
                if not eff.condition.is_true() or eff.is_forall():
                    raise SpecError(f"{domain_file}: conditional/forall effect in {ga.name}")
                (add if eff.value.is_true() else dele).add(_atom(eff.fluent))
            name = "(" + " ".join([la.name, *params]).lower() + ")"
            step = "(" + " ".join([la.name, *rest]).lower() + ")"
            actions.append(
                GroundAction(
                    name,
                    step,
                    agent.lower(),
                    frozenset(pos),
                    frozenset(neg),
                    frozenset(add),
                    frozenset(dele - add),
                )
            )
        init = frozenset(
            _atom(k) for k, v in problem.explicit_initial_values.items() if v.is_true()
        )
        agents = sorted(o.name.lower() for o in problem.objects(agent_t))
        by_step: dict[str, dict[str, GroundAction]] = {}
        for a in actions:
            by_step.setdefault(a.step, {})[a.agent] = a
        return Model(
            domain_file.parent.name, problem, agents, init, actions, by_step, lifted, schemas
        )

    def explain_step(self, step: str) -> str:
        """Why a step has no ground action (for error messages)."""
        name, *args = step[1:-1].split()
        if name not in self.schemas:
            return f"no action schema {name!r} (have {sorted(self.schemas)})"
        sig = self.schemas[name]
        if len(args) != len(sig):
            return f"{name} takes {len(sig)} non-agent argument(s) {[p for p, _ in sig]}"
        for arg, (pname, ptype) in zip(args, sig, strict=True):
            if not self.problem.has_object(arg):
                return f"unknown object {arg!r}"
            objs = {o.name.lower() for o in self.problem.objects(ptype)}
            if arg not in objs:
                return f"{arg!r} is not of type {ptype} (parameter ?{pname})"
        return "its precondition is statically false (pruned by the grounder)"

    def applicable(self, state: frozenset[str], agent: str | None = None) -> list[GroundAction]:
        return [
            a for a in self.actions if (agent is None or a.agent == agent) and a.applicable(state)
        ]


# ---------------------------------------------------------------------------
# Checks
# ---------------------------------------------------------------------------


@dataclass
class Report:
    failures: list[str] = field(default_factory=list)

    def fail(self, msg: str) -> None:
        self.failures.append(msg)
        print(f"  FAIL: {msg}")


def check_monotone(model: Model, rep: Report) -> None:
    """No ground action deletes what another step needs / adds what it forbids."""
    needs: dict[str, set[str]] = {}
    forbids: dict[str, set[str]] = {}
    for a in model.actions:
        for p in a.pre_pos:
            needs.setdefault(p, set()).add(a.step)
        for p in a.pre_neg:
            forbids.setdefault(p, set()).add(a.step)
    bad = 0
    for a in model.actions:
        for d in a.dele:
            others = needs.get(d, set()) - {a.step}
            if others:
                bad += 1
                rep.fail(f"{a.name} deletes {d}, needed by {sorted(others)[:3]}")
        for ad in a.add:
            others = forbids.get(ad, set()) - {a.step}
            if others:
                bad += 1
                rep.fail(f"{a.name} adds {ad}, forbidden by {sorted(others)[:3]}")
    if not bad:
        print(
            "  monotone domain: no action deletes a precondition of another step or "
            "adds a negative precondition of another step -> wrong steps never dead-end"
        )


def _paths(root: Node) -> dict[str, list[tuple[Node, int]]]:
    """step -> [(ancestor, index of the child on the way down)] from the root."""
    out: dict[str, list[tuple[Node, int]]] = {}

    def rec(n: Node, path: list[tuple[Node, int]]) -> None:
        if n.kind == "step":
            out[n.step] = path  # type: ignore[index]
            return
        for i, c in enumerate(n.children):
            rec(c, [*path, (n, i)])

    rec(root, [])
    return out


def _precedes(pt: list[tuple[Node, int]], ps: list[tuple[Node, int]]) -> bool:
    """In a choice-free tree: is t before s in every linearization?"""
    for (nt, it), (ns, is_) in zip(pt, ps, strict=False):
        if nt is not ns:
            break
        if it != is_:
            return nt.kind == "chain" and it < is_
    return False


def check_static(goal: Goal, model: Model, rep: Report) -> bool:
    """Order and condition proof over every choice resolution of the goal."""
    before = len(rep.failures)
    for s in goal.steps():
        missing = [ag for ag in model.agents if ag not in model.by_step.get(s, {})]
        if missing:
            rep.fail(
                f"{goal.name}: step {s} has no ground action for {missing}: {model.explain_step(s)}"
            )
    if len(rep.failures) > before:
        return False
    for lit_pos, atom in goal.condition:
        pred, *args = atom[1:-1].split()
        fl = [f for f in model.problem.fluents if f.name.lower() == pred]
        if (
            not fl
            or len(fl[0].signature) != len(args)
            or not all(model.problem.has_object(a) for a in args)
        ):
            rep.fail(f"{goal.name}: condition atom {atom} is not a ground atom of the domain")
        if not lit_pos and any(atom in a.add for a in model.actions):
            rep.fail(f"{goal.name}: negative condition (not {atom}) can be broken by a step")
    n_variants = 0
    for variant in goal.root.choice_free_variants():
        n_variants += 1
        paths = _paths(variant)
        steps = list(paths)
        for s in steps:
            for act in model.by_step[s].values():
                for p in act.pre_pos - model.init:
                    ok = any(
                        p in model.by_step[t][ag2].add and _precedes(paths[t], paths[s])
                        for t in steps
                        if t != s
                        for ag2 in model.by_step[t]
                    )
                    if not ok:
                        rep.fail(
                            f"{goal.name}: precondition {p} of {act.name} is not "
                            f"achieved by a step ordered before it"
                        )
                for p in act.pre_neg:
                    if p in model.init or any(
                        p in model.by_step[t][ag2].add
                        for t in steps
                        if t != s
                        for ag2 in model.by_step[t]
                    ):
                        rep.fail(
                            f"{goal.name}: negative precondition (not {p}) of "
                            f"{act.name} is made false by the recipe itself"
                        )
        added = set(model.init)
        for s in steps:
            for a in model.by_step[s].values():
                added |= a.add
        for lit_pos, atom in goal.condition:
            if lit_pos and atom not in added:
                rep.fail(f"{goal.name}: condition atom {atom} is never achieved")
        if n_variants > 2000:
            print(f"  note: {goal.name}: >2000 choice resolutions, static proof truncated")
            break
    return len(rep.failures) == before


def _holds(condition: list[Literal], state: frozenset[str]) -> list[str]:
    return [("" if p else "not ") + a for p, a in condition if (a in state) != p]


def replay(
    goal: Goal, model: Model, seq: list[str], rng: random.Random, rep: Report, label: str
) -> bool:
    state = model.init
    for i, s in enumerate(seq):
        agent = rng.choice(model.agents)
        act = model.by_step[s][agent]
        if not act.applicable(state):
            why = sorted(act.pre_pos - state) + [f"not {x}" for x in act.pre_neg & state]
            rep.fail(
                f"{goal.name} [{label}]: step {i} {act.name} not applicable "
                f"(unmet {why}); prefix {seq[:i]}"
            )
            return False
        state = act.apply(state)
    bad = _holds(goal.condition, state)
    if bad:
        rep.fail(f"{goal.name} [{label}]: end state violates {bad}")
        return False
    return True


def wrong_step_episode(
    goal: Goal, model: Model, rng: random.Random, p_wrong: float = 0.5, p_early: float = 0.2
) -> tuple[list[GroundAction], str | None]:
    """Human (first) follows a random linearization; the robot errs at random.

    Returns the joint history and an error message (None when everything worked).
    """
    seq = goal.root.sample(rng)
    goal_steps = set(goal.steps())
    human, robot = (
        ("human", "robot")
        if {"human", "robot"} <= set(model.agents)
        else (model.agents[0], model.agents[-1])
    )
    done: set[str] = set()
    state = model.init
    history: list[GroundAction] = []
    turn = 0
    while len(done & set(seq)) < len(seq):
        if turn % 2 == 0:
            nxt = next(s for s in seq if s not in done)
            act = model.by_step[nxt][human]
        else:
            r = rng.random()
            if r < p_wrong:
                pool = [a for a in model.applicable(state, robot) if a.step not in goal_steps]
            elif r < p_wrong + p_early:
                pool = [
                    a
                    for a in model.applicable(state, robot)
                    if a.step in seq and a.step not in done
                ]
            else:
                pool = []
            if pool:
                act = rng.choice(pool)
            else:
                nxt = next(s for s in seq if s not in done)
                act = model.by_step[nxt][robot]
        if not act.applicable(state):
            return history, (f"{act.name} not applicable after {[a.name for a in history]}")
        state = act.apply(state)
        done.add(act.step)
        history.append(act)
        turn += 1
    bad = _holds(goal.condition, state)
    if bad:
        return history, f"end state violates {bad} after {[a.name for a in history]}"
    return history, None


def check_up_simulator(
    goal: Goal, model: Model, seq: list[str], rng: random.Random, rep: Report
) -> None:
    """Replay on unified-planning's SequentialSimulator and compare states."""
    from unified_planning.shortcuts import SequentialSimulator

    problem = model.problem
    ups_actions = {a.name: a for a in problem.actions}
    state_own = model.init
    with SequentialSimulator(problem=problem) as sim:
        st = sim.get_initial_state()
        for s in seq:
            agent = rng.choice(model.agents)
            act = model.by_step[s][agent]
            name, *args = act.name[1:-1].split()
            params = [problem.object(x) for x in args]
            ai_action = ups_actions[name]
            if not sim.is_applicable(st, ai_action, params):
                rep.fail(f"{goal.name} [UP simulator]: {act.name} not applicable")
                return
            st = sim.apply(st, ai_action, params)
            state_own = act.apply(state_own)

        def up_value(atom: str) -> bool:
            pred, *args = atom[1:-1].split()
            fexp = problem.fluent(pred)(*[problem.object(x) for x in args])
            return bool(st.get_value(fexp).is_true())

        mism = [a for a in state_own if not up_value(a)]
        if mism:
            rep.fail(
                f"{goal.name} [UP simulator]: atoms true in the simulator, false in "
                f"UP: {sorted(mism)[:4]}"
            )
        bad = [a for p, a in goal.condition if up_value(a) != p]
        if bad:
            rep.fail(f"{goal.name} [UP simulator]: end state violates {bad}")


# ---------------------------------------------------------------------------
# pddlgym
# ---------------------------------------------------------------------------


def _gym_name(lit: Any) -> str:
    return (
        "("
        + " ".join([lit.predicate.name, *(str(v).split(":")[0] for v in lit.variables)]).lower()
        + ")"
    )


class GymReplayer:
    """pddlgym's PDDLEnv on the domain, with states/actions as strings."""

    def __init__(self, domain_file: Path, problem_file: Path) -> None:
        sys.modules.setdefault("gym_notices", None)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            from pddlgym.core import PDDLEnv
        self.tmp = tempfile.mkdtemp(prefix="check_kitchen_")
        shutil.copy(problem_file, self.tmp)
        self.env = PDDLEnv(
            str(domain_file), self.tmp, operators_as_actions=True, dynamic_action_space=True
        )

    def close(self) -> None:
        shutil.rmtree(self.tmp, ignore_errors=True)

    def reset(self) -> Any:
        out = self.env.reset()
        return out[0] if isinstance(out, tuple) else out

    def valid(self, obs: Any) -> dict[str, Any]:
        return {_gym_name(a): a for a in self.env.action_space.all_ground_literals(obs)}

    @staticmethod
    def state(obs: Any) -> frozenset[str]:
        return frozenset(_gym_name(lit) for lit in obs.literals)

    def step(self, lit: Any) -> Any:
        return self.env.step(lit)[0]


def check_gym(
    goals: list[Goal], model: Model, gym: GymReplayer, rng: random.Random, rep: Report
) -> None:
    """Replay a linearization and a wrong-step episode per goal on pddlgym."""
    for goal in goals:
        seq_hist = [model.by_step[s][rng.choice(model.agents)] for s in goal.root.sample(rng)]
        ep_hist, err = wrong_step_episode(goal, model, rng)
        if err:
            continue  # already reported by the wrong-step trials
        for label, hist in (("linearization", seq_hist), ("wrong-step episode", ep_hist)):
            obs = gym.reset()
            state = model.init
            for a in hist:
                valid = gym.valid(obs)
                own_valid = {x.name for x in model.applicable(state)}
                if set(valid) != own_valid:
                    rep.fail(
                        f"{goal.name} [pddlgym {label}]: valid actions differ: "
                        f"pddlgym-only {sorted(set(valid) - own_valid)[:4]}, "
                        f"simulator-only {sorted(own_valid - set(valid))[:4]}"
                    )
                    break
                if a.name not in valid:
                    rep.fail(f"{goal.name} [pddlgym {label}]: {a.name} not valid")
                    break
                obs = gym.step(valid[a.name])
                state = a.apply(state)
                if gym.state(obs) != state:
                    rep.fail(
                        f"{goal.name} [pddlgym {label}]: state differs after {a.name}: "
                        f"{sorted(gym.state(obs) ^ state)[:4]}"
                    )
                    break
            else:
                bad = _holds(goal.condition, gym.state(obs))
                if bad:
                    rep.fail(f"{goal.name} [pddlgym {label}]: end state violates {bad}")


# ---------------------------------------------------------------------------
# Driver
# ---------------------------------------------------------------------------


def check_domain(domain: str, args: argparse.Namespace) -> bool:
    print(f"=== domain {domain} ===")
    dom_dir = REPO / "domains" / domain
    domain_file, problem_file = dom_dir / "domain.pddl", dom_dir / "problem.pddl"
    rep = Report()
    rng = random.Random(args.seed)
    try:
        files = spec_files(domain)
        if not files:
            raise SpecError(f"no specs in htn_specs/{domain}/ or htn_specs/{domain}.yaml")
        all_goals = load_goals(files)
        model = Model.load(domain_file, problem_file)
    except SpecError as e:
        print(f"  FAIL: {e}")
        return False
    goals = [g for g in all_goals.values() if not g.abstract]
    n_h = {ag: sum(1 for a in model.actions if a.agent == ag) for ag in model.agents}
    print(f"  spec files: {', '.join(str(f.relative_to(REPO)) for f in files)}")
    print(
        f"  ground actions (UP grounder): {len(model.actions)} "
        f"({', '.join(f'{k} {v}' for k, v in n_h.items())}); "
        f"{len(model.by_step)} distinct steps; "
        f"full typed cross product (pddlgym): {model.lifted_count}"
    )

    check_monotone(model, rep)

    print(f"  {'goal':34s} {'steps':>7s} {'|P_g|':>12s}  file")
    lengths: list[float] = []
    for g in goals:
        lens = g.root.lengths()
        total = sum(lens.values())
        mean_len = sum(n * k for n, k in lens.items()) / total
        lengths.append(mean_len)
        shown = str(min(lens)) if len(lens) == 1 else f"{min(lens)}-{max(lens)}"
        cnt = g.root.count()
        cnt_s = f"{cnt}" if cnt < 10**12 else f"{cnt:.3e}"
        print(f"  {g.name:34s} {shown:>7s} {cnt_s:>12s}  {g.path.name}")
    mean = sum(lengths) / len(lengths) if lengths else 0.0
    print(
        f"  {len(goals)} goals ({len(all_goals) - len(goals)} abstract bases); "
        f"mean length {mean:.2f} steps"
    )
    want = EXPECTED_GOALS.get(domain)
    if want is not None and len(goals) != want:
        rep.fail(f"expected {want} goals, found {len(goals)}")
    by_steps: dict[frozenset[str], list[str]] = {}
    for g in goals:
        by_steps.setdefault(frozenset(g.steps()), []).append(g.name)
    for names in by_steps.values():
        if len(names) > 1:
            print(
                f"  WARNING: goals {names} have the same steps: only their order can tell "
                "them apart"
            )

    proven = [g for g in goals if check_static(g, model, rep)]
    print(
        f"  static proof: {len(proven)}/{len(goals)} goals: every precondition of every "
        "step is achieved by a step ordered before it, every condition atom by the goal"
    )
    goals = proven  # the dynamic checks need every step to be a ground action

    n_ok = 0
    for g in goals:
        ok = all(
            replay(g, model, g.root.sample(rng), rng, rep, f"sample {k}")
            for k in range(args.samples)
        )
        n_ok += ok
        if ok and args.up_samples:
            for _ in range(args.up_samples):
                check_up_simulator(g, model, g.root.sample(rng), rng, rep)
    print(
        f"  sampled replay: {n_ok}/{len(goals)} goals pass {args.samples} random "
        f"linearizations (+{args.up_samples} each on UP's SequentialSimulator)"
    )

    n_ok = 0
    wrong_total = 0
    for g in goals:
        gs = set(g.steps())
        ok = True
        for _ in range(args.trials):
            hist, err = wrong_step_episode(g, model, rng)
            wrong_total += sum(1 for a in hist if a.step not in gs)
            if err:
                rep.fail(f"{g.name} [wrong-step trial]: {err}")
                ok = False
                break
        n_ok += ok
    print(
        f"  wrong-step trials: {n_ok}/{len(goals)} goals pass {args.trials} episodes "
        f"({wrong_total} wrong robot steps in total)"
    )

    if not args.no_pddlgym:
        try:
            gym = GymReplayer(domain_file, problem_file)
        except Exception as e:  # pddlgym raises bare asserts/KeyErrors
            rep.fail(f"pddlgym PDDLEnv does not load the domain: {type(e).__name__}: {e}")
        else:
            try:
                obs = gym.reset()
                if gym.state(obs) != model.init:
                    rep.fail(
                        "pddlgym initial state differs from UP's: "
                        f"{sorted(gym.state(obs) ^ model.init)[:5]}"
                    )
                before = len(rep.failures)
                check_gym(goals, model, gym, rng, rep)
                if len(rep.failures) == before:
                    print(
                        f"  pddlgym: PDDLEnv loads; {2 * len(goals)} replays agree with "
                        "the simulator on valid actions and states at every step"
                    )
            finally:
                gym.close()

    status = "OK" if not rep.failures else f"{len(rep.failures)} FAILURE(S)"
    print(f"  => {domain}: {status}")
    return not rep.failures


def _has_goal_specs(domain: str) -> bool:
    for f in spec_files(domain):
        try:
            data = yaml.safe_load(f.read_text())
        except yaml.YAMLError:
            return True  # let check_domain report the syntax error
        if isinstance(data, dict) and "goals" in data:
            return True
    return False


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--domain", default="kitchen", help="domains/<name> (default kitchen)")
    ap.add_argument("--all", action="store_true", help="check every domain that has specs")
    ap.add_argument("--samples", type=int, default=200, help="linearizations per goal")
    ap.add_argument("--trials", type=int, default=100, help="wrong-step episodes per goal")
    ap.add_argument(
        "--up-samples",
        type=int,
        default=2,
        help="linearizations per goal replayed on UP's SequentialSimulator",
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-pddlgym", action="store_true", help="skip the pddlgym checks")
    args = ap.parse_args(argv)
    warnings.filterwarnings("ignore")
    if args.all:
        domains = sorted(
            d.name
            for d in (REPO / "domains").iterdir()
            if (d / "domain.pddl").exists() and spec_files(d.name)
        )
        skipped = [d for d in domains if not _has_goal_specs(d)]
        for d in skipped:
            print(f"=== domain {d}: skipped (its specs are not 'goals:' CC-HTN specs) ===")
        domains = [d for d in domains if d not in skipped]
    else:
        domains = [args.domain]
    ok = [check_domain(d, args) for d in domains]
    return 0 if all(ok) else 1


if __name__ == "__main__":
    sys.exit(main())
