"""The compiled STRIPS task: integer-indexed atoms, bitmask states, ground actions.

A state (:data:`~cdp_symbolic.types.State`) is a Python ``int`` whose bit ``i`` says
that atom ``i`` holds. Set semantics as in pyperplan's ``task.py``: an action applies
when all of its positive and none of its negative preconditions hold; its successor
is ``(s - delete) | add`` (adds win).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

from cdp_symbolic.types import State


@dataclass(frozen=True, slots=True)
class GroundAction:
    """One ground action; ``step`` is its s-expression with the agent argument removed."""

    name: str
    schema: str
    args: tuple[str, ...]
    agent: str | None
    step: str
    pre_pos: int
    pre_neg: int
    add: int
    delete: int

    def applicable(self, state: State) -> bool:
        """All positive and no negative preconditions hold in ``state``."""
        return state & self.pre_pos == self.pre_pos and not state & self.pre_neg

    def apply(self, state: State) -> State:
        """The successor: delete effects removed, then add effects set."""
        return (state & ~self.delete) | self.add


def iter_bits(mask: int) -> Iterator[int]:
    """Indices of the set bits of ``mask``, lowest first."""
    while mask:
        low = mask & -mask
        yield low.bit_length() - 1
        mask ^= low


def format_step(schema: str, args: Iterable[str]) -> str:
    """The canonical s-expression of a step: ``(pour yogurt blender)``."""
    args = tuple(args)
    return f"({schema}{''.join(' ' + a for a in args)})"


@dataclass(frozen=True, slots=True)
class Signature:
    """An action schema's parameters: names, declared types, and the agent position."""

    name: str
    params: tuple[str, ...]
    types: tuple[str, ...]
    agent_pos: int | None

    @property
    def step_types(self) -> tuple[str, ...]:
        """Parameter types of the agent-free step."""
        return tuple(t for i, t in enumerate(self.types) if i != self.agent_pos)


@dataclass(frozen=True, slots=True, eq=False)
class GroundTask:
    """A grounded planning task with a fast successor generator.

    ``atoms[i]`` names bit ``i``; ``static_mask`` marks atoms no action changes. The
    successor generator indexes each action under one of its dynamic positive
    preconditions, so a state only tests the actions whose key atom holds.
    """

    name: str
    atoms: tuple[str, ...]
    actions: tuple[GroundAction, ...]
    init: State
    goal_pos: int
    goal_neg: int
    objects: tuple[tuple[str, str], ...]
    agents: tuple[str, ...]
    static_mask: int = 0
    signatures: tuple[Signature, ...] = ()
    type_parents: tuple[tuple[str, str | None], ...] = ()
    _by_atom: dict[int, tuple[int, ...]] = field(default_factory=dict, repr=False)
    _unkeyed: tuple[int, ...] = field(default=(), repr=False)
    _masks: tuple[tuple[int, int], ...] = field(default=(), repr=False)
    _atom_index: dict[str, int] = field(default_factory=dict, repr=False)
    _action_index: dict[str, int] = field(default_factory=dict, repr=False)
    _step_index: dict[tuple[str | None, str], int] = field(default_factory=dict, repr=False)

    @classmethod
    def build(
        cls,
        name: str,
        atoms: tuple[str, ...],
        actions: tuple[GroundAction, ...],
        init: State,
        goal_pos: int,
        goal_neg: int,
        objects: tuple[tuple[str, str], ...],
        agents: tuple[str, ...],
        static_mask: int,
        signatures: tuple[Signature, ...] = (),
        type_parents: tuple[tuple[str, str | None], ...] = (),
    ) -> GroundTask:
        """Make a task and its successor-generator index."""
        count: dict[int, int] = {}
        for act in actions:
            for bit in iter_bits(act.pre_pos & ~static_mask):
                count[bit] = count.get(bit, 0) + 1
        by_atom: dict[int, list[int]] = {}
        unkeyed: list[int] = []
        for i, act in enumerate(actions):
            dyn = list(iter_bits(act.pre_pos & ~static_mask))
            if dyn:
                key = min(dyn, key=lambda b: (count[b], b))
                by_atom.setdefault(key, []).append(i)
            else:
                unkeyed.append(i)
        return cls(
            name=name,
            atoms=atoms,
            actions=actions,
            init=init,
            goal_pos=goal_pos,
            goal_neg=goal_neg,
            objects=objects,
            agents=agents,
            static_mask=static_mask,
            signatures=signatures,
            type_parents=type_parents,
            _by_atom={k: tuple(v) for k, v in by_atom.items()},
            _unkeyed=tuple(unkeyed),
            _masks=tuple((a.pre_pos, a.pre_neg) for a in actions),
            _atom_index={a: i for i, a in enumerate(atoms)},
            _action_index={a.name: i for i, a in enumerate(actions)},
            _step_index={(a.agent, a.step): i for i, a in enumerate(actions)},
        )

    # -- successor generation -------------------------------------------------
    def applicable(self, state: State) -> list[int]:
        """Indices of the actions applicable in ``state``, in ascending order."""
        masks = self._masks
        out = [
            i
            for i in self._unkeyed
            if state & masks[i][0] == masks[i][0] and not state & masks[i][1]
        ]
        by_atom = self._by_atom
        dyn = state & ~self.static_mask
        while dyn:
            low = dyn & -dyn
            dyn ^= low
            cands = by_atom.get(low.bit_length() - 1)
            if cands:
                for i in cands:
                    p, n = masks[i]
                    if state & p == p and not state & n:
                        out.append(i)
        out.sort()
        return out

    def successor(self, state: State, action: int) -> State:
        """The state after applying action index ``action`` (not checked for applicability)."""
        act = self.actions[action]
        return (state & ~act.delete) | act.add

    def successors(self, state: State) -> list[tuple[int, State]]:
        """``(action index, successor state)`` for every applicable action."""
        acts = self.actions
        return [(i, (state & ~acts[i].delete) | acts[i].add) for i in self.applicable(state)]

    def is_goal(self, state: State) -> bool:
        """The problem's goal condition holds in ``state``."""
        return state & self.goal_pos == self.goal_pos and not state & self.goal_neg

    # -- names ----------------------------------------------------------------
    def state_atoms(self, state: State) -> frozenset[str]:
        """The set of true ground atoms of ``state``."""
        return frozenset(self.atoms[i] for i in iter_bits(state))

    def atom_index(self, atom: str) -> int | None:
        return self._atom_index.get(atom)

    def action_index(self, name: str) -> int | None:
        """Index of a ground action by its full name, ``(pour yogurt blender robot)``."""
        return self._action_index.get(name)

    def step_action(self, agent: str | None, step: str) -> int | None:
        """Index of the ground action of ``step`` done by ``agent``, if it exists."""
        return self._step_index.get((agent, step))

    @property
    def steps(self) -> tuple[str, ...]:
        """All distinct agent-free steps, sorted."""
        return tuple(sorted({a.step for a in self.actions}))

    def agents_for(self, step: str) -> tuple[str | None, ...]:
        """The agents (None for an agent-free schema) that have a ground action for ``step``."""
        return tuple(ag for ag in (*self.agents, None) if (ag, step) in self._step_index)

    def signature(self, schema: str) -> Signature | None:
        return next((s for s in self.signatures if s.name == schema), None)

    def object_type(self, obj: str) -> str | None:
        return next((t for o, t in self.objects if o == obj), None)

    def is_subtype(self, sub: str, sup: str) -> bool:
        """``sub`` equals ``sup`` or inherits from it."""
        parents = dict(self.type_parents)
        cur: str | None = sub
        while cur is not None:
            if cur == sup:
                return True
            cur = parents.get(cur)
        return False
