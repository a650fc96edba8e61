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


def fd_reachable(problem: Any, conditions: dict[str, Sequence[tuple[bool, str]]]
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
