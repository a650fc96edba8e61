"""``cdp export hddl``: UP's reader reads every file back unchanged, the decompositions
are exactly the spec's linearizations, and Aries's plans pass our own validator."""

from __future__ import annotations

import importlib.util
import itertools
import json
from pathlib import Path

import pytest
from brute import language, shuffle

from cdp_symbolic.cli import main
from cdp_symbolic.export.hddl import MAX_BLOCK_ORDERS, _block_orders, plan_steps, structure
from cdp_symbolic.htn.model import clique

HAS_ARIES = importlib.util.find_spec("up_aries") is not None


def _export(tmp_path: Path, root: Path, name: str) -> Path:
    out = tmp_path / name
    with pytest.raises(SystemExit) as e:
        main(["export", "hddl", str(root / "domains" / name), "--out", str(out)])
    assert e.value.code == 0
    return out


def _read(out: Path, entry: dict):
    from unified_planning.io import PDDLReader

    return PDDLReader().parse_problem(str(out / entry["domain"]), str(out / entry["problem"]))


def _hddl_language(hp) -> set[tuple[str, ...]]:
    """Every primitive sequence a decomposition of ``hp`` yields (brute force; our
    networks are totally ordered or unordered)."""
    from unified_planning.model.htn import Task

    by_task: dict[str, list] = {}
    for m in hp.methods:
        by_task.setdefault(m.achieved_task.task.name, []).append(m)

    def sub_lang(s) -> set[tuple[str, ...]]:
        if isinstance(s.task, Task):
            return set().union(*(net_lang(m) for m in by_task[s.task.name]))
        args = [str(p) for p in s.parameters][:-1]  # the agent is last in our domains
        return {("(" + " ".join([s.task.name, *args]) + ")",)}

    def net_lang(tn) -> set[tuple[str, ...]]:
        subs = {s.identifier: s for s in tn.subtasks}
        to = tn.total_order()
        if to is not None:
            acc: set[tuple[str, ...]] = {()}
            for i in to:
                acc = {x + y for x in acc for y in sub_lang(subs[i])}
            return acc
        assert tn.partial_order() == []  # unordered: the children interleave
        acc = {()}
        for s in tn.subtasks:
            acc = {z for x in acc for y in sub_lang(s) for z in shuffle(x, y)}
        return acc

    return net_lang(hp.task_network)


@pytest.mark.parametrize("name", ["furniture", "kitchen"])
def test_reader_reads_back_every_file(tmp_path, root, name, request):
    dom = request.getfixturevalue(name)
    out = _export(tmp_path, root, name)
    index = json.loads((out / "export.json").read_text())
    assert [g["goal"] for g in index["goals"]] == list(dom.goals.names())
    from cdp_symbolic.export.hddl import export_goals

    written = {g.goal: g.problem for g in export_goals(dom)}
    from unified_planning.model.htn import HierarchicalProblem

    for entry in index["goals"]:
        back = _read(out, entry)
        assert isinstance(back, HierarchicalProblem)
        assert structure(back) == structure(written[entry["goal"]])
        assert len(back.methods) == entry["methods"]


def test_decompositions_are_the_specs_linearizations(furniture, tmp_path, root):
    out = _export(tmp_path, root, "furniture")
    index = json.loads((out / "export.json").read_text())
    for entry in index["goals"]:
        goal = furniture.goals.get(entry["goal"])
        assert _hddl_language(_read(out, entry)) == language(goal.htn), goal.name


def test_mapping_of_each_construct(furniture):
    from cdp_symbolic.export.hddl import export_goals

    table = next(g for g in export_goals(furniture) if g.goal == "Table").problem
    chair = next(g for g in export_goals(furniture) if g.goal == "Chair").problem
    ms = {m.name: m for m in table.methods}
    # the non-interleaving clique: one totally ordered method per order of its blocks
    blocks = [m for m in ms.values() if m.achieved_task.task.name == "t_1_clique"]
    assert len(blocks) == 2 and all(m.total_order() is not None for m in blocks)
    assert {tuple(m.get_subtask(i).task.name for i in m.total_order()) for m in blocks} == {
        ("t_1_0_chain", "t_1_1_chain"),
        ("t_1_1_chain", "t_1_0_chain"),
    }
    # the choice: one method per tool
    assert len([m for m in ms.values() if m.achieved_task.task.name == "t_2_choice"]) == 2
    # an interleaving clique: unordered subtasks
    prep = [m for m in chair.methods if m.achieved_task.task.name == "t_0_clique"]
    assert len(prep) == 1 and prep[0].total_order() is None and prep[0].partial_order() == []
    assert len(prep[0].subtasks) == 4
    # subtask ids are prefixed, never an action's name
    names = {a.name for a in table.actions}
    assert all(
        s.identifier.startswith("s") and s.identifier not in names
        for m in ms.values()
        for s in m.subtasks
    )


def test_block_orders_are_bounded():
    from cdp_symbolic.errors import CdpInputError

    k = next(k for k in itertools.count(2) if __import__("math").factorial(k) > MAX_BLOCK_ORDERS)
    big = clique(*(f"(s{i})" for i in range(k)), interleave=False)
    with pytest.raises(CdpInputError, match="HDDL methods"):
        _block_orders(big, "g")
    assert _block_orders(clique(*(f"(s{i})" for i in range(k - 1)), interleave=False), "g")


def test_options_of_gr_are_refused(tmp_path, root, capsys):
    with pytest.raises(SystemExit) as e:
        main(
            [
                "export",
                "hddl",
                str(root / "domains" / "furniture"),
                "--out",
                str(tmp_path / "o"),
                "--noisy",
                "2",
            ]
        )
    assert e.value.code == 2
    assert "--noisy" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def _replay(task, steps: list[str], agent: str = "human") -> bool:
    state = task.init
    for s in steps:
        a = task.step_action(agent, s)
        if a is None or not task.actions[a].applicable(state):
            return False
        state = task.actions[a].apply(state)
    return True


def test_chain_breaking_sequence_is_refused_by_our_validator(furniture):
    """Executable in the PDDL, but the tool is fetched before the frame is attached:
    the root chain's order is broken. Our validator (GoalBank.is_valid) refuses it."""
    good = [
        "(fetch seat)", "(fetch front_legs)", "(fetch back_legs)", "(fetch backrest)",
        "(attach front_legs seat)", "(attach back_legs seat)", "(attach backrest seat)",
        "(fetch screwdriver)", "(tighten seat screwdriver)", "(flip seat)",
    ]  # fmt: skip
    bad = good[:4] + ["(fetch screwdriver)"] + good[4:7] + good[8:]
    bank = furniture.bank["Chair"]
    bits = bank.vocab.index
    assert _replay(furniture.task, good) and _replay(furniture.task, bad)
    assert bank.is_valid([bits[s] for s in good])
    assert not bank.is_valid([bits[s] for s in bad])


@pytest.mark.skipif(not HAS_ARIES, reason="up-aries (the hddl extra) is not installed")
@pytest.mark.parametrize("name", ["furniture", "kitchen"])
def test_aries_solves_every_goal_and_our_validator_accepts(name, request):
    from unified_planning.engines import PlanGenerationResultStatus as S
    from unified_planning.shortcuts import OneshotPlanner, get_environment

    from cdp_symbolic.export.hddl import export_goals

    get_environment().credits_stream = None
    dom = request.getfixturevalue(name)
    for g in export_goals(dom):
        with OneshotPlanner(name="aries") as planner:
            res = planner.solve(g.problem, timeout=60)
        assert res.status in (S.SOLVED_SATISFICING, S.SOLVED_OPTIMALLY), (g.goal, res.status)
        steps = plan_steps(res.plan, dom.task)
        bank = dom.bank[g.goal]
        assert all(s in bank.vocab.index for s in steps), (g.goal, steps)
        assert bank.is_valid([bank.vocab.index[s] for s in steps]), (g.goal, steps)
        assert _replay(dom.task, steps), (g.goal, steps)
