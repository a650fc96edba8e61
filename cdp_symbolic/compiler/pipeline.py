"""Loading a domain, one named stage a line, each timed through ``logging``:

load specs -> parse (our checks; unified-planning now or later) -> ground
           -> static checks -> policy banks

Every command loads a domain this way; ``cdp-compile`` goes on from here
(:mod:`~cdp_symbolic.compiler.compile`: executability, dead ends, pddlgym,
distinctiveness, and in its workers the CDP table and Fast Downward).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cdp_symbolic.grounding import GroundTask, ground
from cdp_symbolic.grounding.ground import DEFAULT_MAX_GROUND_ACTIONS
from cdp_symbolic.htn import GoalSet, check_goals, find_specs, load_specs
from cdp_symbolic.htn.loader import spec_files
from cdp_symbolic.layout import build_dir
from cdp_symbolic.policies.bank import PolicyBank, build_bank
from cdp_symbolic.timing import Timer  # re-exported: Timer now lives in cdp_symbolic.timing

log = logging.getLogger("cdp_symbolic")


@dataclass
class Domain:
    """A loaded domain: PDDL model, grounded task, goals and their policy bank."""

    domain_dir: Path
    model: Any
    task: GroundTask
    goals: GoalSet
    bank: PolicyBank
    specs_path: Path
    timer: Timer = field(default_factory=Timer)

    @property
    def name(self) -> str:
        return self.domain_dir.name

    def input_files(self) -> list[Path]:
        return [
            Path(self.model.domain_path),
            Path(self.model.problem_path),
            *spec_files(self.specs_path),
        ]


def load(
    domain_dir: Path | str,
    specs: Path | str | None = None,
    problem: str | None = None,
    timer: Timer | None = None,
    *,
    max_ground_actions: int = DEFAULT_MAX_GROUND_ACTIONS,
    parse_up: bool = True,
    on_checked: Callable[[GoalSet, Any], None] | None = None,
    build: Path | str | None = None,
) -> Domain:
    """load specs -> parse -> ground -> static checks -> policy banks.

    The specs come first: they are cheap to read, so a missing or broken spec is
    reported in well under a second, before unified-planning parses the PDDL.
    Grounding refuses (CdpInputError) past ``max_ground_actions`` estimated actions.
    It reads the checked outlines of the files; ``parse_up=False`` leaves
    unified-planning's reading to the first use of ``model.problem`` (or to
    ``on_checked(goals, model)``, called once the files have passed the checks).

    Fast from a compile: with ``parse_up``, unified-planning reads the files only
    when ``build`` (default ``build/<name>``, :func:`default_out`) holds no compile of
    exactly these files (:func:`~cdp_symbolic.compiler.loaded.check_build`: the
    recorded input hash, the toolkit version); one notice on the progress logger
    says why. A fresh compile already passed that reading and every check, so the
    load then never imports unified-planning (``model.problem`` still parses on first
    use). The task, goals and bank are the same either way: both ground the outlines.
    """
    from cdp_symbolic.pddl import load_domain
    from cdp_symbolic.pddl.progress import PROGRESS_LOGGER, heartbeat

    timer = timer or Timer()
    domain_dir = Path(domain_dir)
    with timer.stage("load specs"):
        specs_path = Path(specs) if specs is not None else find_specs(domain_dir)
        with heartbeat(f"loading specs {specs_path}"):
            goals = load_specs(specs_path)
    with timer.stage("parse"):
        model = load_domain(domain_dir, problem, parse_up=False)
    if parse_up:
        from cdp_symbolic.compiler.loaded import check_build, input_files

        with timer.stage("compiled?"):
            files = input_files(model.domain_path, model.problem_path, spec_files(specs_path))
            status = check_build(domain_dir, files, build)
        if not status.fresh:
            logging.getLogger(PROGRESS_LOGGER).info("%s", status.notice())
            with timer.stage("parse (unified-planning)"):
                model.problem  # noqa: B018 - unified-planning's reading and its checks, now
    if on_checked is not None:
        on_checked(goals, model)
    with timer.stage("ground"):
        task = ground(model, max_ground_actions)
    with timer.stage("static checks"), heartbeat("checking specs against the domain"):
        check_goals(task, goals)
    with timer.stage("policy banks"), heartbeat(f"building {len(goals)} policy banks"):
        bank = build_bank(goals, task.steps)
    return Domain(domain_dir, model, task, goals, bank, specs_path, timer)


def default_out(domain_dir: Path) -> Path:
    """Where ``cdp-compile`` writes by default (:func:`cdp_symbolic.layout.build_dir`)."""
    return build_dir(domain_dir)


def rng_for(seed: int) -> np.random.Generator:
    return np.random.default_rng(seed)
