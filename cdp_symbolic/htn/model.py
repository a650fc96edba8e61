"""CC-HTN values: clique/chain networks of steps, and goals built from them (SPEC §2).

A goal's network is a tree of :class:`Node`. ``CHAIN`` children run in order,
``CLIQUE`` children in any order (interleaving unless ``interleave=False``, in which
case each child runs as one uninterrupted block), ``CHOICE`` runs exactly one child.

The walks here use an explicit stack, so they work at any depth. The policy code
recurses on the tree; the loader therefore refuses networks nested deeper than
:data:`MAX_DEPTH` composites.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from enum import Enum

from cdp_symbolic.errors import Location

MAX_DEPTH = 100
"""Composites (chain/clique/choice) a network may nest. The policy code recurses about
four Python frames per level and fails near 247 levels under the default recursion
limit of 1000; 100 leaves room for the callers' own frames."""


class NodeKind(Enum):
    STEP = "step"
    CHAIN = "chain"
    CLIQUE = "clique"
    CHOICE = "choice"


@dataclass(frozen=True, slots=True)
class Node:
    """One CC-HTN node. ``step`` is set for STEP nodes, ``children`` for the others."""

    kind: NodeKind
    step: str | None = None
    children: tuple[Node, ...] = ()
    interleave: bool = True
    id: str | None = None
    where: Location = field(default=Location(), compare=False)

    def steps(self) -> tuple[str, ...]:
        """The steps of this subtree, left to right."""
        return tuple(str(n.step) for n in self.walk() if n.kind is NodeKind.STEP)

    def has_choice(self) -> bool:
        return any(n.kind is NodeKind.CHOICE for n in self.walk())

    def walk(self) -> Iterator[Node]:
        """Pre-order traversal."""
        todo = [self]
        while todo:
            n = todo.pop()
            yield n
            todo.extend(reversed(n.children))

    def depth(self) -> int:
        """Composites on the longest root-to-leaf path (a step alone has depth 0)."""
        best, todo = 0, [(self, 0)]
        while todo:
            n, above = todo.pop()
            if n.kind is not NodeKind.STEP:
                best = max(best, above + 1)
                todo.extend((c, above + 1) for c in n.children)
        return best


def step(name: str) -> Node:
    return Node(NodeKind.STEP, step=name)


def chain(*children: Node | str, id: str | None = None) -> Node:
    return Node(NodeKind.CHAIN, children=_nodes(children), id=id)


def clique(*children: Node | str, interleave: bool = True, id: str | None = None) -> Node:
    return Node(NodeKind.CLIQUE, children=_nodes(children), interleave=interleave, id=id)


def choice(*children: Node | str, id: str | None = None) -> Node:
    return Node(NodeKind.CHOICE, children=_nodes(children), id=id)


def _nodes(children: tuple[Node | str, ...]) -> tuple[Node, ...]:
    return tuple(step(c) if isinstance(c, str) else c for c in children)


Literal = tuple[bool, str]  # (positive?, ground atom "(in oats pan)")


@dataclass(frozen=True, slots=True)
class Goal:
    """A named goal: its CC-HTN and an optional ground PDDL goal condition."""

    name: str
    htn: Node
    condition: tuple[Literal, ...] = ()
    where: Location = field(default=Location(), compare=False)
    # one per literal of ``condition``: the ``condition``/``add_condition`` line it came from
    condition_where: tuple[Location, ...] = field(default=(), compare=False)

    @property
    def steps(self) -> tuple[str, ...]:
        return self.htn.steps()


@dataclass(frozen=True, slots=True)
class GoalSet:
    """The goals of one domain, in file order, plus the files they came from."""

    goals: tuple[Goal, ...]
    sources: tuple[str, ...] = ()

    def __len__(self) -> int:
        return len(self.goals)

    def names(self) -> tuple[str, ...]:
        return tuple(g.name for g in self.goals)

    def get(self, name: str) -> Goal | None:
        return next((g for g in self.goals if g.name == name), None)
