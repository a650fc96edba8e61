"""CC-HTN values: clique/chain networks of steps, and goals built from them (SPEC §2).

A goal's network is a tree of :class:`Node`. ``CHAIN`` children run in order,
``CLIQUE`` children in any order (interleaving unless ``interleave=False``, in which
case each child runs as one uninterrupted block), ``CHOICE`` runs exactly one child.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

from cdp_symbolic.errors import Location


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
        if self.kind is NodeKind.STEP:
            return (self.step,)  # type: ignore[return-value]
        return tuple(s for c in self.children for s in c.steps())

    def has_choice(self) -> bool:
        return self.kind is NodeKind.CHOICE or any(c.has_choice() for c in self.children)

    def walk(self):  # noqa: ANN201 - a generator of Node
        """Pre-order traversal."""
        yield self
        for c in self.children:
            yield from c.walk()


def step(name: str) -> Node:
    return Node(NodeKind.STEP, step=name)


def chain(*children: Node | str, id: str | None = None) -> Node:  # noqa: A002
    return Node(NodeKind.CHAIN, children=_nodes(children), id=id)


def clique(*children: Node | str, interleave: bool = True, id: str | None = None) -> Node:  # noqa: A002
    return Node(NodeKind.CLIQUE, children=_nodes(children), interleave=interleave, id=id)


def choice(*children: Node | str, id: str | None = None) -> Node:  # noqa: A002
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
