"""The study's options (issue 15, item 1) through the Python API and ``cdp eval``."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cdp_symbolic.baselines.registry import METHODS
from cdp_symbolic.cli import _run
from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.evaluation.options import EvalOptions, GScale, Informativeness, Ties, Width
from cdp_symbolic.evaluation.runner import plan_jobs, run_jobs
from cdp_symbolic.inference.tracker import Tracker
from cdp_symbolic.planning import CdpCost, Expander, Root, TreeConfig
from cdp_symbolic.planning.costs import cosine, future_belief, scaled_generality
from cdp_symbolic.planning.tree import Node


def test_options_round_trip_and_refuse_bad_input() -> None:
    o = EvalOptions.from_mapping(
        {
            "g-scale": "per-step",
            "ties": "random",
            "lambda1": 2,
            "width": "full",
            "informativeness": "change",
        }
    )
    assert EvalOptions.from_mapping(o.to_json()) == o
    assert EvalOptions() == EvalOptions.from_mapping({})
    with pytest.raises(CdpInputError, match="did you mean ties"):
        EvalOptions.from_mapping({"tie": "order"})
    with pytest.raises(CdpInputError, match="did you mean full"):
        EvalOptions.from_mapping({"width": "ful"})
    with pytest.raises(CdpInputError):
        EvalOptions.from_mapping({"epsilon": 2.0})


def _leaf(kitchen):
    tr = Tracker(kitchen.task, kitchen.bank)
    tr.apply("human", "(gather oats)")
    ex = Expander(kitchen.task, kitchen.bank, TreeConfig(depth=2))
    root = Root(tr.state, tr.done, tr.belief)
    start = Node(tr.state, tr.done, tr.belief, np.ones(len(kitchen.bank)))
    n1 = ex.child(start, ex.robot_moves(start)[0])
    return root, ex.child(n1, ex.human_moves(n1, None)[0])


def test_g_scales_and_informativeness_by_hand(kitchen) -> None:
    root, leaf = _leaf(kitchen)
    g = float(root.belief @ leaf.lik)
    assert scaled_generality(root, leaf, GScale.PROBABILITY) == pytest.approx(g)
    assert scaled_generality(root, leaf, GScale.PER_STEP) == pytest.approx(g**0.5)
    assert scaled_generality(root, leaf, GScale.GOALS) == pytest.approx(
        float(root.belief[leaf.lik > 0].sum())
    )
    cos = cosine(root.belief, future_belief(leaf))
    j_sim, _ = CdpCost(1.0, 10.0)(root, leaf)
    j_chg, _ = CdpCost(1.0, 10.0, Informativeness.CHANGE)(root, leaf)
    assert j_sim == pytest.approx((1 - g) + 10 * (1 - cos))
    assert j_chg == pytest.approx((1 - g) + 10 * cos)


def test_widths(kitchen) -> None:
    from cdp_symbolic.evaluation.runner import fit_ngram

    tr = Tracker(kitchen.task, kitchen.bank)
    tr.apply("human", "(gather oats)")
    node = Node(tr.state, tr.done, tr.belief, np.ones(len(kitchen.bank)))
    every = Expander(kitchen.task, kitchen.bank, TreeConfig()).moves(tr.state, tr.done, "robot")
    full = Expander(kitchen.task, kitchen.bank, TreeConfig(width=Width.FULL)).robot_moves(node)
    top = Expander(kitchen.task, kitchen.bank, TreeConfig()).robot_moves(node)
    ng = Expander(
        kitchen.task,
        kitchen.bank,
        TreeConfig(width=Width.NGRAM),
        ngram=fit_ngram(kitchen.bank, 0, samples=50),
    )
    # full width: every move, in the order of the top-B rule (issue 22), which it extends
    assert sorted(full, key=lambda m: m.step) == every and len(top) == 5
    assert full[:5] == top
    assert len(ng.robot_moves(node, ("(gather oats)",))) == 5


def test_random_ties_are_seeded_paired_and_counted(furniture) -> None:
    jobs = plan_jobs(["cdp", "recursive-bayes"], len(furniture.bank), 2)
    opts = EvalOptions(ties=Ties.RANDOM)
    one = run_jobs(furniture.task, furniture.bank, jobs, 5, 1, opts)
    two = run_jobs(furniture.task, furniture.bank, jobs, 5, 2, opts)
    dump = [json.dumps(e.to_json(), sort_keys=True) for e in one]
    assert dump == [json.dumps(e.to_json(), sort_keys=True) for e in two]
    order = run_jobs(furniture.task, furniture.bank, jobs, 5, 1, EvalOptions())
    assert sum(e.tie_decisions for e in order) > 0  # the furniture goals tie often
    # the human's first step is the same draw whatever the tie rule
    for a, b in zip(one, order, strict=True):
        assert a.turns[0].step == b.turns[0].step


def test_every_method_runs_under_every_option(furniture) -> None:
    jobs = plan_jobs(list(METHODS), len(furniture.bank), 1, [0])
    for opts in (
        EvalOptions(informativeness=Informativeness.CHANGE, g_scale=GScale.GOALS),
        EvalOptions(
            g_scale=GScale.PER_STEP, width=Width.FULL, lambda1=2.0, lambda2=5.0, epsilon=0.1
        ),
        EvalOptions(width=Width.NGRAM, ties=Ties.RANDOM),
    ):
        eps = run_jobs(furniture.task, furniture.bank, jobs, 0, 1, opts)
        assert len(eps) == len(METHODS)


def test_cdp_eval_takes_the_options_and_old_names(capsys, root, tmp_path) -> None:
    argv = [
        "eval",
        str(root / "domains" / "furniture"),
        "--methods",
        "cdp,igm,bd-original",
        "--trials",
        "1",
        "--ties",
        "random",
        "--g-scale",
        "goals",
        "--informativeness",
        "change",
        "--width",
        "full",
        "--lambda2",
        "5",
        "--out",
        str(tmp_path / "o"),
    ]
    assert _run(argv, None) == 0
    out = capsys.readouterr()
    assert "'igm' is now called 'igm-best-leaf'" in out.err
    res = json.loads((tmp_path / "o" / "results.json").read_text())
    assert list(res["methods"]) == ["cdp", "igm-best-leaf", "bd-original"]
    assert res["config"]["options"]["ties"] == "random"
    assert res["config"]["options"]["lambda2"] == 5.0
    assert set(res["paired"]["methods"]) == {"igm-best-leaf", "bd-original"}
    md = (tmp_path / "o" / "results.md").read_text()
    assert "Paired against cdp" in md and "ties random" in md and "belief model" in md
    assert not (tmp_path / "o" / "ablation.png").exists()  # no ablation ran


def test_default_methods_are_the_papers_with_floor_and_ceiling(capsys, root, tmp_path) -> None:
    """No --methods: the paper's four plus passive and oracle; expectimax is opt-in
    (issue 20: all 13 took 320 s for --trials 3)."""
    from cdp_symbolic.commands.evaluate import DEFAULT_METHODS

    assert DEFAULT_METHODS == (
        "cdp",
        "igm-original",
        "vanilla-cdp",
        "bd-original",
        "passive",
        "oracle",
    )
    assert all(m in METHODS for m in DEFAULT_METHODS)
    expectimax = {m for m, spec in METHODS.items() if spec.human is not None}
    assert expectimax == {"expect-entropy", "expect-cdp"} and not expectimax & {*DEFAULT_METHODS}
    argv = ["eval", str(root / "domains" / "furniture"), "--goals", "Stool", "--trials", "1"]
    assert _run([*argv, "--out", str(tmp_path / "o")], None) == 0
    res = json.loads((tmp_path / "o" / "results.json").read_text())
    assert list(res["methods"]) == list(DEFAULT_METHODS)
    assert res["config"]["goals"] == ["Stool"]
    # an expectimax method runs when it is named
    assert _run([*argv, "--methods", "expect-cdp", "--out", str(tmp_path / "x")], None) == 0
    res = json.loads((tmp_path / "x" / "results.json").read_text())
    assert list(res["methods"]) == ["expect-cdp"]
    capsys.readouterr()
    readme = (root / "README.md").read_text()
    assert "Without `--methods`, `cdp eval` runs the\npaper's four" in readme
