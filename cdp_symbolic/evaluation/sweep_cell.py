"""One cell of a sweep: what a worker runs and the rows it returns.

Below ``sweep.py`` (planning, cache, orchestration), ``sweep_backends.py`` (joblib,
Ray) and ``sweep_output.py`` (tables, plots), which all import it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from cdp_symbolic.errors import CdpError
from cdp_symbolic.evaluation.sweep_study import Cell, factor_names

RUN_COLUMNS = (
    "goal",
    "trial",
    "seed",
    "goal_steps",
    "steps_taken",
    "turns",
    "robot_turns",
    "tie_decisions",
)


def columns() -> tuple[str, ...]:
    """The runs table's columns: every factor, the episode's identity, its metrics."""
    from cdp_symbolic.evaluation.metrics import METRICS

    return ("domain", *factor_names(), *RUN_COLUMNS, *METRICS)


@dataclass(frozen=True, slots=True)
class CellJob:
    """What a worker needs besides the domain's task and bank (small, picklable)."""

    index: int
    cell: Cell
    goals: tuple[int, ...]
    trials: int
    seed: int


def run_cell(task: Any, bank: Any, job: CellJob) -> list[dict[str, Any]]:
    """One cell's episodes as table rows, in the runner's job order (goal, trial)."""
    from cdp_symbolic.evaluation.metrics import episode_metrics
    from cdp_symbolic.evaluation.runner import plan_jobs, run_jobs

    jobs = plan_jobs([job.cell.method], len(bank), job.trials, list(job.goals))
    try:
        episodes = run_jobs(task, bank, jobs, job.seed, 1, job.cell.options)
    except CdpError as err:
        raise CdpError(f"cell {job.index + 1} {describe(job.cell)}: {err}") from err
    base = job.cell.factors()
    rows = []
    for e in episodes:
        rows.append(
            {
                **base,
                "goal": e.goal,
                "trial": e.trial,
                "seed": job.seed,
                "goal_steps": e.goal_steps,
                "steps_taken": e.steps_taken,
                "turns": len(e.turns),
                "robot_turns": len(e.turns[1::2]),  # human first
                "tie_decisions": e.tie_decisions,
                **episode_metrics(e),
            }
        )
    return rows


def describe(cell: Cell) -> str:
    """``furniture/cdp[epsilon=0.1]``: the factors that differ from the defaults."""
    from cdp_symbolic.evaluation.options import EvalOptions

    default = EvalOptions().to_json()
    diff = [f"{k}={v}" for k, v in cell.options.to_json().items() if v != default[k]]
    return f"{cell.domain}/{cell.method}" + (f"[{', '.join(diff)}]" if diff else "")
