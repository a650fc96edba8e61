"""Fast Downward reachability: one helper process, the same input text and results as
unified-planning's OneshotPlanner(name="fast-downward") (`fd_reachable_up`)."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pytest

from cdp_symbolic.compiler import reachability as R
from cdp_symbolic.errors import CdpError

GOOD = Path(__file__).parent / "data" / "good"
REAL_FD_ROOT = R._fd_root()

# In-test goals: negative literals, a goal true initially, unreachable goals, duplicates,
# and names the writer mangles ("2nd" -> o_2nd, "Box" -> box, "Done" -> done).
TINY_CONDITIONS = {
    "reach": ((True, "(at Box)"),),
    "with negative": ((True, "(at Box)"), (False, "(in_storage Box)")),
    "only negative": ((False, "(in_storage Box)"),),
    "already true": ((True, "(in_storage Box)"),),
    "unreachable": ((True, "(at 2nd)"),),
    "no action": ((True, "(Done Box)"),),
    "duplicate": ((True, "(at Box)"), (True, "(at Box)")),
}
# mini: domain constants (blender), typed agents; (blended bowl) needs (= ?c blender)
MINI_CONDITIONS = {
    "smoothie": ((True, "(in yogurt blender)"), (True, "(blended blender)")),
    "negative": ((True, "(holding human yogurt)"), (False, "(on-counter strawberry)")),
    "unreachable": ((True, "(blended bowl)"),),
}


@pytest.fixture(scope="module")
def tiny():
    """A STRIPS problem with no negative preconditions: a negative goal literal changes
    the domain's :requirements, so both kinds of goal text are exercised."""
    from unified_planning.shortcuts import (
        BoolType,
        Fluent,
        InstantaneousAction,
        Object,
        Problem,
        UserType,
    )

    item = UserType("Item")
    in_storage = Fluent("in_storage", BoolType(), i=item)
    at = Fluent("at", BoolType(), i=item)
    done = Fluent("Done", BoolType(), i=item)
    fetch = InstantaneousAction("fetch", i=item)
    i = fetch.parameter("i")
    fetch.add_precondition(in_storage(i))
    fetch.add_effect(at(i), True)
    fetch.add_effect(in_storage(i), False)
    p = Problem("Tiny-Store")
    for f in (in_storage, at, done):
        p.add_fluent(f, default_initial_value=False)
    p.add_action(fetch)
    box, second = Object("Box", item), Object("2nd", item)
    p.add_objects([box, second])
    p.set_initial_value(in_storage(box), True)
    p.add_goal(at(box))
    return p


@pytest.fixture(scope="module")
def mini():
    from cdp_symbolic.pddl import load_domain

    return load_domain(GOOD / "mini").problem


@pytest.fixture(scope="module")
def painted():
    from cdp_symbolic.compiler.pipeline import load

    return load(GOOD / "painted", GOOD / "painted_specs")


def _conditions(dom) -> dict:
    return {g.name: g.condition for g in dom.goals.goals}


def _assert_texts_match(problem, conditions: dict) -> None:
    from unified_planning.io import PDDLWriter

    texts = R._Texts(problem)  # one per problem: later goals reuse the first writer
    assert conditions and all(conditions.values())
    for name, cond in conditions.items():
        writer = PDDLWriter(R._goal_problem(problem, cond))
        domain, text = texts.texts(cond)
        assert domain == writer.get_domain(), name
        assert text == writer.get_problem(), name


def test_goal_texts_are_what_pddl_writer_writes(kitchen, furniture, painted, tiny, mini) -> None:
    """Byte for byte, for every goal of the domains with goals and the in-test goals."""
    for dom in (kitchen, furniture, painted):
        _assert_texts_match(dom.model.problem, _conditions(dom))
    _assert_texts_match(tiny, TINY_CONDITIONS)
    _assert_texts_match(mini, MINI_CONDITIONS)
    assert any(not pos for cond in TINY_CONDITIONS.values() for pos, _ in cond)


def test_negative_goal_literal_text(tiny) -> None:
    _, text = R._Texts(tiny).texts(TINY_CONDITIONS["with negative"])
    assert " (:goal (and \n           (at box)\n           (not (in_storage box))\n" in text
    domain, _ = R._Texts(tiny).texts(TINY_CONDITIONS["only negative"])
    assert ":negative-preconditions" in domain
    assert ":negative-preconditions" not in R._Texts(tiny).texts(TINY_CONDITIONS["reach"])[0]


def test_same_results_as_unified_planning(kitchen, furniture, tiny, mini) -> None:
    kitchen_some = dict(list(_conditions(kitchen).items())[::10])  # 3 goals
    for problem, conditions in (
        (furniture.model.problem, _conditions(furniture)),
        (kitchen.model.problem, kitchen_some),
        (tiny, TINY_CONDITIONS),
        (mini, MINI_CONDITIONS),
    ):
        new = R.fd_reachable(problem, conditions)
        assert new == fd_reachable_up(problem, conditions)
        assert list(new) == list(conditions)
    assert R.fd_reachable(tiny, {"empty": ()}) == {}


def test_unreachable_goal_is_not_solved(tiny, mini) -> None:
    res = R.fd_reachable(tiny, TINY_CONDITIONS)
    assert res["unreachable"] == (False, None)
    assert res["no action"] == (False, None)
    assert res["already true"] == (True, 0)
    assert R.fd_reachable(mini, MINI_CONDITIONS)["unreachable"] == (False, None)


def test_fresh_translator_fallback_gives_the_same_results(furniture, tiny) -> None:
    for problem, conditions in (
        (furniture.model.problem, _conditions(furniture)),
        (tiny, TINY_CONDITIONS),
    ):
        assert R._fd_run(problem, conditions, fork=False) == R._fd_run(
            problem, conditions, fork=True
        )


@pytest.fixture
def tracked(monkeypatch, tmp_path):
    """Temp files under tmp_path; every helper the run started, for checking it ended."""
    helpers: list = []
    start = R._Helper.__init__

    def init(self, *args) -> None:
        start(self, *args)
        helpers.append(self)

    monkeypatch.setattr(R._Helper, "__init__", init)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    return helpers, tmp_path


def _assert_cleaned_up(helpers: list, tmp_path: Path) -> None:
    assert helpers and all(h.proc.poll() is not None for h in helpers)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("fork", [True, False])
def test_translator_failure_raises_naming_goal_and_exit_code(
    tiny, tracked, monkeypatch, fork
) -> None:
    texts = R._Texts.texts
    bad = TINY_CONDITIONS["with negative"]

    def broken(self, cond):
        domain, text = texts(self, cond)
        return domain, text.replace("(:init", "(:init (", 1) if cond == bad else text

    monkeypatch.setattr(R._Texts, "texts", broken)
    with pytest.raises(CdpError) as err:
        R._fd_run(tiny, {"reach": TINY_CONDITIONS["reach"], "Broken Goal": bad}, fork=fork)
    msg = str(err.value)
    assert msg == (
        "Fast Downward failed on goal 'Broken Goal': translator exit code 31: Reason: Missing ')'"
    )
    _assert_cleaned_up(*tracked)


def test_interrupt_kills_the_helper_and_removes_temp_files(tiny, tracked, monkeypatch) -> None:
    def interrupt(name, reply):
        raise KeyboardInterrupt

    monkeypatch.setattr(R, "_outcome", interrupt)
    with pytest.raises(KeyboardInterrupt):
        R.fd_reachable(tiny, TINY_CONDITIONS)
    _assert_cleaned_up(*tracked)


@pytest.mark.skipif(os.name != "posix", reason="a shell script stands in for downward")
def test_missing_or_failing_fast_downward_raises(tiny, tracked, monkeypatch, tmp_path_factory):
    """No driver: the helper dies; no build: FD's exit code 36; search crash: its code."""
    fake = tmp_path_factory.mktemp("fd")
    monkeypatch.setattr(R, "_fd_root", lambda: fake)
    reach = {"reach": TINY_CONDITIONS["reach"]}
    with pytest.raises(CdpError, match="'reach': helper exit code 1: .*No module named 'driver'$"):
        R.fd_reachable(tiny, reach)
    shutil.copytree(REAL_FD_ROOT / "driver", fake / "driver")
    with pytest.raises(CdpError, match="'reach': helper exit code 36: Could not find build"):
        R.fd_reachable(tiny, reach)
    bin_dir = fake / "builds" / "release" / "bin"
    bin_dir.mkdir(parents=True)
    (bin_dir / "fast_downward").symlink_to(REAL_FD_ROOT / "builds/release/bin/fast_downward")
    with pytest.raises(CdpError, match="helper exit code 36: Could not find 'downward'"):
        R.fd_reachable(tiny, reach)
    (bin_dir / "downward").write_text("#!/bin/sh\necho search went wrong\nexit 32\n")
    (bin_dir / "downward").chmod(0o755)
    with pytest.raises(CdpError) as err:
        R.fd_reachable(tiny, reach)
    assert str(err.value) == (
        "Fast Downward failed on goal 'reach': search exit code 32: search went wrong"
    )
    _assert_cleaned_up(*tracked)


def test_cache_answers_without_fast_downward(furniture, monkeypatch) -> None:
    conds = _conditions(furniture)
    out, cache = R.fd_reachable_cached(furniture.model, conds, {})
    assert out == R.fd_reachable(furniture.model.problem, conds)
    monkeypatch.setattr(R, "fd_reachable", None)  # a cache hit never calls it
    assert R.fd_reachable_cached(furniture.model, conds, cache) == (out, cache)


# -- the reference: unified-planning's own Fast Downward call, one goal at a time


def fd_reachable_up(
    problem: Any, conditions: dict[str, Sequence[tuple[bool, str]]]
) -> dict[str, tuple[bool, int | None]]:
    """The reference :func:`fd_reachable`: unified-planning's OneshotPlanner per goal."""
    from unified_planning.engines import PlanGenerationResultStatus as Status
    from unified_planning.shortcuts import OneshotPlanner

    ok = {Status.SOLVED_SATISFICING, Status.SOLVED_OPTIMALLY}
    out: dict[str, tuple[bool, int | None]] = {}
    for name, cond in conditions.items():
        if not cond:
            continue
        with OneshotPlanner(name="fast-downward") as planner:
            planner.skip_checks = True
            res = planner.solve(R._goal_problem(problem, cond))
        plan = res.plan
        out[name] = (res.status in ok, len(plan.actions) if plan is not None else None)
    return out
