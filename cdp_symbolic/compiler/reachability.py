"""Independent confirmation by Fast Downward (through unified-planning) that each
goal condition is reachable from the problem's initial state."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from cdp_symbolic.errors import CdpError


def _goal_problem(problem: Any, condition: Sequence[tuple[bool, str]]) -> Any:
    from unified_planning.shortcuts import And, Not

    q = problem.clone()
    q.clear_goals()
    lits = []
    for positive, atom in condition:
        name, *args = atom[1:-1].split()
        exp = q.fluent(name)(*(q.object(a) for a in args))
        lits.append(exp if positive else Not(exp))
    q.add_goal(And(lits) if lits else True)
    return q


def fd_reachable(
    problem: Any, conditions: dict[str, Sequence[tuple[bool, str]]]
) -> dict[str, tuple[bool, int | None]]:
    """{goal: (solved?, plan length)} for every non-empty condition, via Fast Downward.

    One goal at a time: unified-planning's expression manager is not thread-safe.
    Fast Downward itself runs as a subprocess, so a caller may run this whole function
    in one background thread while it does work that does not touch unified-planning.
    """
    try:
        from unified_planning.engines import PlanGenerationResultStatus as Status
        from unified_planning.shortcuts import OneshotPlanner
    except ImportError as err:  # pragma: no cover - a broken install
        raise CdpError("unified-planning is not installed") from err

    ok = {Status.SOLVED_SATISFICING, Status.SOLVED_OPTIMALLY}

    def solve(item: tuple[str, Sequence[tuple[bool, str]]]) -> tuple[str, tuple[bool, int | None]]:
        name, cond = item
        q = _goal_problem(problem, cond)
        with OneshotPlanner(name="fast-downward") as planner:
            planner.skip_checks = True
            res = planner.solve(q)
        plan = res.plan
        return name, (res.status in ok, len(plan.actions) if plan is not None else None)

    return dict(solve(item) for item in conditions.items() if item[1])


FD_CONFIG = "fast-downward lama-first"  # what OneshotPlanner(name="fast-downward") runs


def _fd_key(model: Any, condition: Sequence[tuple[bool, str]]) -> str:
    import hashlib

    h = hashlib.sha256()
    for part in (FD_CONFIG, model.domain_text, model.problem_text, repr(tuple(condition))):
        h.update(part.encode() + b"\0")
    return h.hexdigest()


def fd_reachable_cached(
    model: Any, conditions: dict[str, Sequence[tuple[bool, str]]], cache: dict[str, Any]
) -> tuple[dict[str, tuple[bool, int | None]], dict[str, Any]]:
    """:func:`fd_reachable`, asking Fast Downward only about conditions not in ``cache``.

    ``cache`` maps a hash of (planner, domain text, problem text, condition) to the
    earlier ``[solved, plan length]``; Fast Downward is deterministic, so an entry is
    as good as a new run. Returns the results and the cache of the goals seen now.
    """
    keys = {name: _fd_key(model, cond) for name, cond in conditions.items() if cond}
    hits = {
        k: v
        for k, v in cache.items()
        if isinstance(v, list) and len(v) == 2 and isinstance(v[0], bool)
    }
    todo = {name: conditions[name] for name, k in keys.items() if k not in hits}
    fresh = fd_reachable(model.problem, todo) if todo else {}
    out: dict[str, tuple[bool, int | None]] = {}
    new_cache: dict[str, Any] = {}
    for name, k in keys.items():
        ok, length = fresh[name] if name in fresh else tuple(hits[k])
        out[name] = (bool(ok), length)
        new_cache[k] = [bool(ok), length]
    return out, new_cache
