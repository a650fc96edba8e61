"""What a person sees of a PDDL state, derived from its atoms for any domain.

Static atoms (no action changes them) are left out. A true atom ``(p a)`` puts ``a``
in the place or property ``p`` (``in-storage`` is the shelf, ``at-workspace`` the
workspace, ``cooked`` a property); ``(p a b)`` puts ``a`` inside ``b``'s box (``(in oats
pan)``: the pan holds oats); atoms of other arities are listed as they are. A domain's
``aliases.yaml`` may name the places (``labels: {in-storage: Shelf}``); by default a
predicate's name is its label, dashes as spaces.
"""

from __future__ import annotations

from typing import Any

from cdp_symbolic.grounding.task import GroundTask, iter_bits


def label(pred: str, labels: dict[str, str]) -> str:
    return labels.get(pred, pred.replace("-", " ").replace("_", " "))


def state_view(
    task: GroundTask, state: int, labels: dict[str, str] | None = None
) -> dict[str, Any]:
    """``{"places": [{"label", "predicate", "items"}], "containers": [{"name",
    "items": [[predicate, item]]}], "other": [atom]}``, each sorted."""
    labels = labels or {}
    places: dict[str, list[str]] = {}
    boxes: dict[str, list[list[str]]] = {}
    other: list[str] = []
    for bit in iter_bits(state & ~task.static_mask):
        parts = task.atoms[bit].strip("()").split()
        if len(parts) == 2:
            places.setdefault(parts[0], []).append(parts[1])
        elif len(parts) == 3:
            boxes.setdefault(parts[2], []).append([parts[0], parts[1]])
        else:
            other.append(task.atoms[bit])
    order = list(labels)  # a labelled place comes first, in the file's order
    keys = sorted(places, key=lambda p: (order.index(p) if p in order else len(order), p))
    return {
        "places": [
            {"label": label(p, labels), "predicate": p, "items": sorted(places[p])} for p in keys
        ],
        "containers": [{"name": b, "items": sorted(boxes[b])} for b in sorted(boxes)],
        "other": sorted(other),
    }


def state_after(task: GroundTask, turns: list[tuple[str, str | None]]) -> int:
    """The PDDL state after ``(agent, step)`` turns (``None``: a pass) from the start."""
    state = task.init
    for agent, step in turns:
        if step is None:
            continue
        a = task.step_action(agent, step)
        if a is None:
            raise ValueError(f"no ground action {agent}:{step}")
        state = task.successor(state, a)
    return state
