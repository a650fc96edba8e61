"""The dead-end check when the static proof fails: an exhaustive search (issue 20).

Wrong robot steps must never leave the human unable to finish the goal. When the
static proof does not cover a goal, every position of an episode (state, done-set,
whose turn) is searched breadth-first, under a stated bound; past it the compile
refuses unless ``--allow-unproved``. Tested against a brute-force reference (levels of
positions reached in exactly k turns) on random tasks, and on another author's lab
bench: a PCR mix that must stay free of ethanol, which 50 samples passed.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import networks
from test_fast_checks import task_and_goal

from cdp_symbolic.compiler.compile import Options, compile_domain
from cdp_symbolic.compiler.pipeline import load
from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.grounding.task import GroundAction, GroundTask
from cdp_symbolic.htn.model import Goal, GoalSet
from cdp_symbolic.policies import build_bank, deadends
from cdp_symbolic.policies.bank import GoalBank
from cdp_symbolic.policies.checks import CheckResult, check_no_dead_ends, input_error
from cdp_symbolic.policies.deadends import (
    DEAD_END_LIMIT,
    SEARCH_UNIT,
    check_dead_ends,
    order_violation,
    search_dead_ends,
)

REPO = Path(__file__).resolve().parents[1]
LAB_ROOT = Path(__file__).parent / "data" / "bad" / "dead_end"
LAB = LAB_ROOT / "domains" / "lab"
LAB_SPEC = LAB_ROOT / "htn_specs" / "lab" / "bench.yaml"
PASS = ("robot", None)


# -- the reference ----------------------------------------------------------------------


def _condition_holds(task: GroundTask, goal: GoalBank, state: int) -> bool:
    for positive, atom in goal.goal.condition:
        i = task.atom_index(atom)
        if (i is not None and bool((state >> i) & 1)) != positive:
            return False
    return True


def brute_dead_end(task: GroundTask, goal: GoalBank) -> int | None:
    """The fewest turns of any episode that ends in a dead end (None: none does).

    Level k holds the positions first reached after exactly k turns, each found by
    trying every ground action (no joint keys, masks or parents). A failure at a
    position of level k takes k turns (the condition fails, or the human has no step
    left), or k + 1 (the human's next step is not applicable).
    """
    names, index = goal.vocab.steps, goal.vocab.index
    level: set[tuple[int, int, bool]] = {(task.init, 0, False)}
    seen: set[tuple[int, int, bool]] = set()
    k = 0
    while level:
        nxt: set[tuple[int, int, bool]] = set()
        step_fails = False
        for state, done, robot_turn in level:
            if goal.is_complete(done):
                if not _condition_holds(task, goal, state):
                    return k
                continue
            if robot_turn:
                nxt.add((state, done, False))
                for act in task.actions:
                    bit = index.get(act.step)
                    if act.agent != "robot" or not act.applicable(state):
                        continue
                    if bit is not None and (done >> bit) & 1:
                        continue
                    nxt.add((act.apply(state), done | (0 if bit is None else 1 << bit), False))
                continue
            enabled = goal.enabled(done)
            if not enabled:
                return k
            for b in enabled:
                a = task.step_action("human", names[b])
                if a is None or not task.actions[a].applicable(state):
                    step_fails = True
                    continue
                nxt.add((task.actions[a].apply(state), done | (1 << b), True))
        if step_fails:
            return k + 1
        seen |= level
        level = nxt - seen
        k += 1
    return None


def with_passes(res: CheckResult) -> list[tuple[str, str | None]]:
    """The counterexample's turns, with the robot's passes put back (the human moves
    first, and no one moves twice in a row)."""
    out: list[tuple[str, str | None]] = []
    for agent, step in res.counterexample:
        expected = "human" if len(out) % 2 == 0 else "robot"
        if agent != expected:
            assert agent == "human", res.counterexample  # the robot never moves twice
            out.append(PASS)
        out.append((agent, step))
    return out


def replays_to_its_failure(task: GroundTask, goal: GoalBank, res: CheckResult) -> None:
    """Play the counterexample: every turn is legal, the goal is not complete before its
    end, and the end fails the way the result says."""
    turns = with_passes(res)
    index = goal.vocab.index
    last_is_failing = res.step is not None or res.reason.endswith("cannot do the step")
    state, done = task.init, 0
    for k, (agent, step) in enumerate(turns):
        assert not goal.is_complete(done)
        if step is None:
            continue
        bit = index[step]
        if agent == "human":
            assert bit in goal.enabled(done)
        a = task.step_action(agent, step)
        if k == len(turns) - 1 and last_is_failing:
            assert a is None or not task.actions[a].applicable(state)
            assert agent == "human"
            return
        assert a is not None and task.actions[a].applicable(state)
        assert not (done >> bit) & 1
        state, done = task.actions[a].apply(state), done | (1 << bit)
    if res.is_condition:
        assert goal.is_complete(done) and not _condition_holds(task, goal, state)
    else:
        assert res.is_stuck and not goal.is_complete(done) and not goal.enabled(done)


@settings(max_examples=400, deadline=None)
@given(task_and_goal())
def test_the_search_equals_the_brute_force_on_random_tasks(pair) -> None:
    task, goal = pair
    res = search_dead_ends(task, goal)
    assert res is not None and res.exact and res.unit == SEARCH_UNIT
    best = brute_dead_end(task, goal)
    assert res.ok == (best is None), (res, best)
    if not res.ok:
        assert len(with_passes(res)) == best  # a shortest counterexample
        replays_to_its_failure(task, goal, res)


@settings(max_examples=150, deadline=None)
@given(task_and_goal())
def test_past_the_bound_the_search_gives_up(pair) -> None:
    task, goal = pair
    full = search_dead_ends(task, goal)
    assert full is not None
    tight = search_dead_ends(task, goal, limit=full.states - 1)
    # a failure found before the bound is still reported; a proof needs every position
    assert tight is None or (not tight.ok and tight == full) or full.states == 1


AGENTS = ("human", "robot")


@st.composite
def mischief(draw, atoms: int = 5):
    """A goal whose own steps mostly execute, and a robot with two extra steps (x0, x1)
    that add and delete atoms: dead ends after wrong robot steps, out-of-order robot
    steps and unreachable conditions, at every depth."""
    net = draw(networks(max_steps=5))
    cond = tuple((draw(st.booleans()), f"(p{i})") for i in range(draw(st.integers(0, 2))))
    bank = build_bank(GoalSet((Goal("g", net, cond),)), ["(x0)", "(x1)"])
    mask = st.integers(0, (1 << atoms) - 1)

    def sparse(k: int) -> int:
        out = draw(mask)
        for _ in range(k - 1):
            out &= draw(mask)
        return out

    actions = []
    for s in bank.vocab.steps:
        first = None
        for agent in AGENTS:
            if s.startswith("(x") and agent == "human":
                continue
            pos = sparse(4)
            extra = s.startswith("(x")  # a wrong step: deletes more
            masks = (pos, sparse(5) & ~pos, sparse(2), sparse(2 if extra else 5))
            if first is not None and draw(st.booleans()):
                masks = first
            first = masks
            name = f"({s[1:-1]} {agent})"
            actions.append(GroundAction(name, s[1:-1], (), agent, s, *masks))
    names = tuple(f"(p{i})" for i in range(atoms))
    init = draw(mask) | draw(mask)
    task = GroundTask.build("t", names, tuple(actions), init, 0, 0, (), AGENTS, 0)
    return task, bank.goals[0]


@settings(max_examples=400, deadline=None)
@given(mischief())
def test_the_search_equals_the_brute_force_with_a_mischievous_robot(pair) -> None:
    test_the_search_equals_the_brute_force_on_random_tasks.hypothesis.inner_test(pair)


# -- the lab bench: another author's domain ---------------------------------------------------


@pytest.fixture(scope="module")
def lab():
    return load(LAB)


def test_the_lab_dead_end_is_found_exactly_and_is_shortest(lab) -> None:
    pcr = lab.bank["PCR Mix"]
    why = order_violation(lab.task, pcr)
    assert why == "negative condition (not (contains tube ethanol)) can be made false by an action"
    res = check_dead_ends(lab.task, lab.bank, np.random.default_rng(0), 50)
    assert res.proved == ("Precipitation",) and res.uncovered == (("PCR Mix", why),)
    (fail,) = res.failures
    assert fail.exact and fail.reason == "dead end: goal condition unreachable"
    assert fail.unmet == ("(not (contains tube ethanol))",)
    assert ("robot", "(fetch ethanol)") in fail.counterexample
    assert ("robot", "(add ethanol tube)") in fail.counterexample
    assert len(with_passes(fail)) == brute_dead_end(lab.task, pcr) == 6
    replays_to_its_failure(lab.task, pcr, fail)


def test_fifty_samples_miss_the_lab_dead_end(lab) -> None:
    """Why sampling was not enough: the 50-sample check (the compile's default) passes
    the PCR mix for most seeds, the exhaustive search never does."""
    pcr = lab.bank["PCR Mix"]
    missed = sum(
        check_no_dead_ends(lab.task, pcr, np.random.default_rng(s), 50).ok for s in range(10)
    )
    assert missed >= 5
    assert not search_dead_ends(lab.task, pcr).ok


def test_the_lab_compile_refuses_at_the_condition_line(tmp_path) -> None:
    with pytest.raises(CdpInputError) as info:
        compile_domain(LAB, tmp_path / "o", opts=Options(fd=False))
    err = info.value
    assert not (tmp_path / "o").exists()
    assert (Path(err.path), err.line) == (LAB_SPEC, 18)
    assert "add_condition:" in LAB_SPEC.read_text().splitlines()[err.line - 1]
    assert err.message.startswith(
        "goal 'PCR Mix': dead end: goal condition unreachable after [human:(add buffer tube), "
        "robot:(fetch ethanol), "
    )
    assert err.message.endswith(
        f": unmet (not (contains tube ethanol)) (exact over 16098 {SEARCH_UNIT})"
    )


def _cli(*argv: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run(
        [sys.executable, "-m", "cdp_symbolic.cli", "compile", *argv],
        capture_output=True,
        text=True,
        cwd=REPO,
        env=env,
        timeout=300,
    )


def test_the_lab_cli_exits_2_with_the_error_as_its_first_and_only_line(tmp_path) -> None:
    out = _cli(str(LAB), "--out", str(tmp_path / "o"), "--no-fd")
    assert out.returncode == 2, out.stderr
    lines = out.stderr.splitlines()
    assert len(lines) == 1, out.stderr  # no progress line before it, said once
    assert lines[0].startswith(f"{LAB_SPEC}:18:58: error: goal 'PCR Mix': dead end: ")
    assert "Traceback" not in out.stderr and not (tmp_path / "o").exists()


# -- proved by the search, and past the bound ----------------------------------------------


def _safe_lab(tmp_path: Path) -> tuple[Path, Path]:
    """The lab with the ethanol's cabinet opened only once the tube holds the polymerase,
    the primer and the dNTPs: by then the PCR mix is complete (its buffer goes in
    first), so no episode gets ethanol into it. The static proof still fails (an action
    adds ethanol); the search proves it, over every position."""
    dom = tmp_path / "domains" / "lab"
    shutil.copytree(LAB, dom)
    domain = (dom / "domain.pddl").read_text()
    edits = [
        (
            "(:types agent reagent tube - object)",
            "(:types agent reagent tube - object)\n  (:constants polymerase primer dntp - reagent)",
        ),
        ("(in-cabinet ?r - reagent)", "(in-cabinet ?r - reagent)\n    (cabinet-open)"),
        (
            "(and (in-cabinet ?r) (not (on-shelf ?r)))",
            "(and (cabinet-open) (in-cabinet ?r) (not (on-shelf ?r)))",
        ),
        (
            "    :effect (and (on-shelf ?r))))",
            "    :effect (and (on-shelf ?r)))\n\n  (:action open-cabinet\n"
            "    :parameters (?t - tube ?a - agent)\n"
            "    :precondition (and (contains ?t polymerase) (contains ?t primer)"
            " (contains ?t dntp) (not (cabinet-open)))\n"
            "    :effect (and (cabinet-open))))",
        ),
    ]
    for old, new in edits:
        assert domain.count(old) == 1, old
        domain = domain.replace(old, new)
    (dom / "domain.pddl").write_text(domain)
    problem = (dom / "problem.pddl").read_text()
    old = "buffer polymerase primer dntp ethanol salt - reagent"
    assert problem.count(old) == 1
    (dom / "problem.pddl").write_text(problem.replace(old, "buffer ethanol salt - reagent"))
    spec = tmp_path / "pcr.yaml"
    text = LAB_SPEC.read_text()
    spec.write_text(text[: text.index("  - name: Precipitation")])
    return dom, spec


def test_a_goal_the_proof_misses_is_proved_by_the_search(tmp_path) -> None:
    dom, spec = _safe_lab(tmp_path)
    d = load(dom, spec)
    res = check_dead_ends(d.task, d.bank, np.random.default_rng(0), 50)
    assert res.proved == () and [g for g, _ in res.uncovered] == ["PCR Mix"]
    assert res.failures == () and res.sampled == ()
    (found,) = res.searched
    assert found.ok and found.exact and found.states == brute_positions(d.task, d.bank["PCR Mix"])
    assert res.describe() == (
        f"proved by exhaustive search for 1 goal (at most {found.states:,} of "
        f"{DEAD_END_LIMIT:,} {SEARCH_UNIT})"
    )
    rep = compile_domain(dom, tmp_path / "o", spec, Options(fd=False))
    assert rep.manifest["checks"]["dead_ends"] == res.describe()
    assert "allow_unproved" not in rep.manifest["options"]  # the default is not recorded


def brute_positions(task: GroundTask, goal: GoalBank) -> int:
    """Every position of every episode, by brute force (for a goal with no dead end)."""
    index, names = goal.vocab.index, goal.vocab.steps
    todo, seen = [(task.init, 0, False)], {(task.init, 0, False)}
    while todo:
        state, done, robot_turn = todo.pop()
        if goal.is_complete(done):
            continue
        nxt = []
        if robot_turn:
            nxt.append((state, done, False))
            for act in task.actions:
                bit = index.get(act.step)
                if act.agent == "robot" and act.applicable(state) and not (done >> bit) & 1:
                    nxt.append((act.apply(state), done | (1 << bit), False))
        else:
            for b in goal.enabled(done):
                act = task.actions[task.step_action("human", names[b])]
                nxt.append((act.apply(state), done | (1 << b), True))
        for p in nxt:
            if p not in seen:
                seen.add(p)
                todo.append(p)
    return len(seen)


def test_past_the_bound_the_goal_is_refused_unless_allowed(tmp_path) -> None:
    dom, spec = _safe_lab(tmp_path)
    d = load(dom, spec)
    res = check_dead_ends(d.task, d.bank, np.random.default_rng(0), 20, limit=50)
    (fail,) = res.failures
    assert not fail.ok and fail.counterexample == ()
    assert fail.describe() == (
        "no proof that wrong robot steps cannot cause a dead end: the static proof does not "
        "apply (negative condition (not (contains tube ethanol)) can be made false by an "
        f"action) and the exhaustive search went past its bound of 50 {SEARCH_UNIT}; "
        "--allow-unproved accepts the goal on 20 sampled histories"
    )
    err = input_error(d.bank, list(res.failures))
    assert err.path == spec and "name: PCR Mix" in spec.read_text().splitlines()[err.line - 1]
    allowed = check_dead_ends(
        d.task, d.bank, np.random.default_rng(0), 20, limit=50, allow_unproved=True
    )
    assert allowed.failures == () and [r.ok for r in allowed.sampled] == [True]
    assert allowed.describe() == (
        f"unproved: sampled 20 joint histories for 1 goal past the search bound (50 {SEARCH_UNIT})"
    )


def test_allow_unproved_does_not_hide_a_dead_end_the_samples_find(lab) -> None:
    res = check_dead_ends(
        lab.task, lab.bank, np.random.default_rng(0), 3000, limit=50, allow_unproved=True
    )
    (fail,) = res.failures
    assert not fail.exact and fail.reason.startswith("dead end")


def test_compile_past_the_bound_exits_2_and_allow_unproved_samples(
    tmp_path, monkeypatch, capsys
) -> None:
    from cdp_symbolic.cli import _run

    dom, spec = _safe_lab(tmp_path)
    monkeypatch.setattr(deadends, "DEAD_END_LIMIT", 50)
    argv = [str(dom), "--specs", str(spec), "--no-fd", "--out", str(tmp_path / "o")]
    assert _run(argv, "compile") == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"{spec}:12:")
    assert "went past its bound of 50 positions" in err[0] and "--allow-unproved" in err[0]
    assert not (tmp_path / "o").exists()
    assert _run([*argv, "--allow-unproved"], "compile") == 0
    out = capsys.readouterr().out
    assert "dead_ends unproved: sampled 50 joint histories for 1 goal" in " ".join(out.split())
    rep = compile_domain(dom, tmp_path / "o", spec, Options(fd=False, allow_unproved=True))
    assert not rep.written  # the flag is part of the inputs: the same run is unchanged
    assert rep.manifest["options"]["allow_unproved"] is True
    with pytest.raises(CdpInputError, match="went past its bound"):
        compile_domain(dom, tmp_path / "o", spec, Options(fd=False))  # not reused without it


# -- one line per distinct error -------------------------------------------------------------


def test_goals_failing_alike_at_one_place_share_a_line(tmp_path) -> None:
    """Variants of the PCR mix inherit its condition: the same dead end at the same line
    is said once, naming the goals; a variant whose counterexample differs gets its own."""
    spec = tmp_path / "variants.yaml"
    spec.write_text(
        LAB_SPEC.read_text()
        + "\n  - name: PCR Mix Primed\n    extends: PCR Mix\n"
        + '    add_condition: "(and (contains tube primer))"\n'
        + "\n  - name: PCR Mix Salted\n    extends: PCR Mix\n    insert:\n"
        + '      - into: root\n        nodes: ["(add salt tube)"]\n'
    )
    with pytest.raises(CdpInputError) as info:
        compile_domain(LAB, tmp_path / "o", spec, Options(fd=False))
    lines = str(info.value).splitlines()
    assert len(lines) == 2
    assert lines[0].startswith(f"{spec}:18:58: error: goals 'PCR Mix', 'PCR Mix Primed': dead end")
    assert lines[0].endswith(f"(exact over 16098 {SEARCH_UNIT})")  # the same search, too
    assert lines[1].startswith(f"{spec}:18:58: error: goal 'PCR Mix Salted': dead end")


def test_failures_alike_but_found_differently_share_a_line_without_the_count(lab) -> None:
    a = CheckResult(
        "PCR Mix",
        False,
        True,
        10,
        (("human", "(add buffer tube)"),),
        "dead end: step not applicable",
        ("(on-shelf buffer)",),
        SEARCH_UNIT,
    )
    b = CheckResult("Precipitation", False, True, 12, *_fields(a)[4:])
    text = str(input_error(lab.bank, [a, b]))  # the same step line in the base
    assert text.count("\n") == 0, text
    assert "goals 'PCR Mix', 'Precipitation': dead end: step not applicable: " in text
    assert text.endswith("unmet precondition (on-shelf buffer)")  # no "(exact over ...)"


def _fields(r: CheckResult) -> tuple:
    return tuple(getattr(r, f) for f in r.__slots__)
