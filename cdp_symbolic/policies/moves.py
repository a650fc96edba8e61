"""What an agent can do now: its applicable ground actions whose step is not done yet.

One definition shared by the belief tracker, the planner's expander and the
executability check, so that they cannot drift apart. The check uses two faster forms
of :func:`is_open`, kept here beside it (and tested against it): mask arithmetic on
one ``int`` per (state, done-set) pair (:func:`joint_masks`), and the same on packed
``numpy`` rows of many pairs at once (:class:`PackedMoves`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cdp_symbolic.grounding.task import GroundTask, iter_bits
from cdp_symbolic.policies.bank import StepVocab
from cdp_symbolic.types import DoneSet, State


@dataclass(frozen=True, slots=True)
class Move:
    """``agent`` does ``step`` via ground action ``action``; ``bit`` is the step's
    vocabulary bit (None: a step outside the vocabulary, never marked done)."""

    agent: str
    step: str
    action: int
    bit: int | None


def is_open(task: GroundTask, vocab: StepVocab, state: State, done: DoneSet, action: int) -> bool:
    """Ground action ``action`` is applicable in ``state`` and its step is not in ``done``
    (a step outside the vocabulary is never done)."""
    act = task.actions[action]
    if not act.applicable(state):
        return False
    bit = vocab.index.get(act.step)
    return bit is None or not (done >> bit) & 1


def open_moves(
    task: GroundTask, vocab: StepVocab, state: State, done: DoneSet, agent: str | None
) -> list[Move]:
    """Every move of ``agent`` that :func:`is_open` allows, by ascending action index (the
    tracker counts a step outside the vocabulary as a move that carries no evidence)."""
    index = vocab.index
    out = []
    for a in task.applicable(state):
        act = task.actions[a]
        if act.agent != agent:
            continue
        bit = index.get(act.step)
        if bit is None or not (done >> bit) & 1:  # is_open, applicability already known
            out.append(Move(act.agent, act.step, a, bit))
    return out


JointMasks = tuple[int, int, int, int]
"""``(care, want, keep, add)`` of one ground action over joint keys (:func:`joint_key`)."""


def joint_key(task: GroundTask, state: State, done: DoneSet) -> int:
    """``state`` and ``done`` as one ``int``: the state's atoms low, the done-set above."""
    return (done << len(task.atoms)) | state


def joint_masks(task: GroundTask, vocab: StepVocab, action: int) -> JointMasks:
    """:func:`is_open` and the successor as mask arithmetic on a joint key.

    With ``key = joint_key(task, state, done)``, ``is_open(task, vocab, state, done,
    action)`` is ``key & care == want``, and ``(key & keep) | add`` is the joint key of
    ``(task.successor(state, action), done | {the action's step})``. Contradictory
    preconditions give a ``want`` with a bit outside ``care``: never open.
    """
    act = task.actions[action]
    bit = vocab.index.get(act.step)
    done = 0 if bit is None else 1 << (len(task.atoms) + bit)
    care = act.pre_pos | act.pre_neg | done
    want = act.pre_pos | (1 << care.bit_length() if act.pre_pos & act.pre_neg else 0)
    return care, want, ~act.delete, act.add | done


COLUMNS = 64  # a packed pair is one uint64


@dataclass(frozen=True, eq=False)
class PackedMoves:
    """:func:`is_open` and the successor for many pairs at once, on uint64 ``numpy`` rows.

    A row packs a pair ``(state, done)`` of a search that starts at ``(base, {})`` and
    does only the packed actions, each step at most once: bit c < len(atoms) is atom
    ``atoms[c]``, then one bit per step of ``steps``. The other atoms are not stored:
    one that no packed action changes keeps its value in ``base``; one that only the
    actions of a single step change, all alike, is ``base``'s value until that step is
    done and the step's effect after (``derived``: atom -> (step column, value after)).
    For such pairs ``open`` is :func:`is_open` and ``apply`` packs the successor pair.
    """

    atoms: tuple[int, ...]
    steps: tuple[int, ...]
    derived: dict[int, tuple[int, int]]
    base: State
    care: np.ndarray  # per packed action: the bits its test reads ...
    want: np.ndarray  # ... and the values it wants there
    keep: np.ndarray  # per packed action: the bits its successor keeps ...
    add: np.ndarray  # ... and those it sets (its step's done bit included)

    def pack(self, state: State, done: DoneSet) -> int:
        """The row of ``(state, done)`` (its derived atoms must follow the rule)."""
        n = len(self.atoms)
        row = sum(((state >> a) & 1) << c for c, a in enumerate(self.atoms))
        return row | sum(((done >> b) & 1) << (n + c) for c, b in enumerate(self.steps))

    def unpack(self, row: int) -> tuple[State, DoneSet]:
        """The pair ``(state, done)`` of one row."""
        row, n, state = int(row), len(self.atoms), self.base
        for a, (col, value) in self.derived.items():
            if (row >> col) & 1:
                state = state | (1 << a) if value else state & ~(1 << a)
        for c, a in enumerate(self.atoms):
            state = state | (1 << a) if (row >> c) & 1 else state & ~(1 << a)
        done = sum(((row >> (n + c)) & 1) << b for c, b in enumerate(self.steps))
        return State(state), DoneSet(done)

    def done_sets(self, rows: np.ndarray) -> np.ndarray:
        """The done-sets of ``rows`` over ``steps`` (bit j: ``steps[j]``)."""
        return rows >> np.uint64(len(self.atoms))

    def open(self, rows: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """Whether ``actions[k]`` (indices into the packed actions) is open at ``rows[k]``."""
        return (rows & self.care[actions]) == self.want[actions]

    def apply(self, rows: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """The row after ``actions[k]`` at ``rows[k]`` (not checked for being open)."""
        return (rows & self.keep[actions]) | self.add[actions]


def pack_moves(
    task: GroundTask, vocab: StepVocab, actions: Sequence[int], steps: Sequence[int], base: State
) -> PackedMoves | None:
    """:class:`PackedMoves` for ``actions`` (their steps among ``steps``), or None when
    a row would need more than :data:`COLUMNS` bits."""
    acts = [task.actions[a] for a in actions]
    bits = [vocab.index.get(act.step) for act in acts]
    if any(b is not None and b not in steps for b in bits):
        raise ValueError("an action's step is not among the packed steps")
    changes: dict[int, set[tuple[int | None, int]]] = {}  # atom -> {(step, value after)}
    for act, b in zip(acts, bits, strict=True):
        for a in iter_bits(act.add | act.delete):
            changes.setdefault(a, set()).add((b, (act.add >> a) & 1))
    column = {b: c for c, b in enumerate(steps)}
    derived: dict[int, tuple[int, int]] = {}
    for a, ways in changes.items():
        (b, value), *more = ways
        every = all(
            (act.add | act.delete) >> a & 1 for act, s in zip(acts, bits, strict=True) if s == b
        )
        if b is not None and not more and every:
            derived[a] = (column[b], value)
    atoms = tuple(a for a in sorted(changes) if a not in derived)
    n = len(atoms)
    if n + len(steps) > COLUMNS:
        return None
    derived = {a: (n + c, value) for a, (c, value) in derived.items()}
    at = {a: c for c, a in enumerate(atoms)}

    def cols(mask: int) -> int:  # the row bits of the stored atoms of ``mask``
        return sum(1 << at[a] for a in iter_bits(mask) if a in at)

    masks: list[list[int]] = [[], [], [], []]  # care, want, keep, add
    for act, b in zip(acts, bits, strict=True):
        need = {} if b is None else {n + column[b]: 0}  # row bit -> the value it must have
        never = False
        pre = [(a, 1) for a in iter_bits(act.pre_pos)] + [(a, 0) for a in iter_bits(act.pre_neg)]
        for a, value in pre:
            if a in at:
                bit, want = at[a], value
            elif a in derived and derived[a][1] != (base >> a) & 1:
                bit, want = derived[a][0], int(derived[a][1] == value)
            else:  # the atom keeps its base value
                never |= (base >> a) & 1 != value
                continue
            never |= need.setdefault(bit, want) != want
        done = 0 if b is None else 1 << (n + column[b])
        masks[0].append(0 if never else sum(1 << c for c in need))  # never: care 0, want 1
        masks[1].append(1 if never else sum(1 << c for c, v in need.items() if v))
        masks[2].append(((1 << COLUMNS) - 1) & ~cols(act.delete))
        masks[3].append(cols(act.add) | done)
    arrays = [np.array(m, np.uint64) for m in masks]
    return PackedMoves(atoms, tuple(steps), derived, base, *arrays)
