"""`cdp diagnose`: wcd, E[T_id], P(T_id < |g|) and revealing steps against brute force."""

from __future__ import annotations

import json
import math
import re
from fractions import Fraction

import numpy as np
import pytest
from brute import language
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import networks

from cdp_symbolic.cli import _run
from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.htn.model import Goal, GoalSet, Node, chain, choice, clique, step
from cdp_symbolic.inference.distinct import distinctiveness, done_sets
from cdp_symbolic.inference.distinct_mc import sampled_distinctiveness
from cdp_symbolic.policies import build_bank

Seq = tuple[str, ...]


def _bank(nets: list[Node]):
    return build_bank(GoalSet(tuple(Goal(f"g{i}", n) for i, n in enumerate(nets))))


def _prefixes(lang: set[Seq]) -> set[Seq]:
    return {s[:t] for s in lang for t in range(len(s) + 1)}


def _common(x: Seq, y: Seq) -> int:
    n = 0
    while n < min(len(x), len(y)) and x[n] == y[n]:
        n += 1
    return n


def brute(nets: list[Node]):
    """Every quantity by enumerating every linearization of every goal."""
    langs = [language(n) for n in nets]
    pre = [_prefixes(lang) for lang in langs]
    k = len(nets)
    wcd = [
        [max(_common(x, y) for x in langs[a] for y in langs[b]) for b in range(k)] for a in range(k)
    ]
    out = []
    for g, lang in enumerate(langs):
        e, before, reveal = Fraction(0), Fraction(0), {}
        w = Fraction(1, len(lang))
        for seq in lang:
            t_id = next(
                (
                    t
                    for t in range(len(seq) + 1)
                    if [h for h in range(k) if seq[:t] in pre[h]] == [g]
                ),
                None,
            )
            if t_id is None:
                e += w * len(seq)
                continue
            e += w * t_id
            before += w if t_id < len(seq) else 0
            if t_id > 0:
                reveal[seq[t_id - 1]] = reveal.get(seq[t_id - 1], 0) + w
        out.append((e, before, reveal))
    return wcd, pre, out


def _check(nets: list[Node]) -> None:
    bank = _bank(nets)
    got = distinctiveness(bank)
    wcd, pre, ident = brute(nets)
    assert [list(r) for r in got.wcd] == wcd
    for (a, b), w in got.witness.items():
        assert len(w) == wcd[a][b] and w in pre[a] and w in pre[b]
        # the lexicographically least of the longest common prefixes
        assert w == min(p for p in pre[a] & pre[b] if len(p) == len(w))
    assert set(got.witness) == {(a, b) for a in range(len(nets)) for b in range(a + 1, len(nets))}
    for gi, (e, before, reveal) in zip(got.identification, ident, strict=True):
        assert gi.expected_id_steps == e
        assert gi.p_identified_before_end == before
        assert gi.revealing == reveal
    # the pass visits exactly the (D, L) with |L| >= 2 of some prefix
    states = set()
    for p in set().union(*pre):
        alive = frozenset(h for h in range(len(nets)) if p in pre[h])
        if len(alive) >= 2:
            states.add((frozenset(p), alive))
    assert got.states == len(states)


@settings(max_examples=120, deadline=None)
@given(st.lists(networks(max_steps=5), min_size=2, max_size=3))
def test_random_specs_match_brute_force(nets: list[Node]) -> None:
    _check(nets)


@settings(max_examples=60, deadline=None)
@given(st.lists(networks(max_steps=6, choice=False), min_size=2, max_size=4))
def test_random_specs_without_choices_match_brute_force(nets: list[Node]) -> None:
    _check(nets)


@settings(max_examples=150, deadline=None)
@given(networks(max_steps=6), st.integers(0, 63))
def test_done_set_count_matches_brute_force(net: Node, allowed_bits: int) -> None:
    bank = _bank([net])
    g = bank.goals[0]
    allowed = bank.vocab.mask(s for i, s in enumerate(bank.vocab.steps) if allowed_bits >> i & 1)
    names = {s for i, s in enumerate(bank.vocab.steps) if allowed_bits >> i & 1}
    sets = {frozenset(p) for p in _prefixes(language(net)) if set(p) <= names}
    inc, comp = done_sets(g.root, allowed)
    assert inc + comp == len(sets)
    assert comp == sum(1 for d in sets if g.is_complete(bank.vocab.mask(d)))


def test_known_small_domain() -> None:
    # a -> b only versus a, b in any order: (a b) keeps both, (b a) reveals the clique
    nets = [chain("(a)", "(b)", "(c)"), clique("(a)", "(b)", "(d)")]
    got = distinctiveness(_bank(nets))
    assert got.wcd == ((3, 2), (2, 3))
    assert got.witness[(0, 1)] == ("(a)", "(b)")
    chain_id, clique_id = got.identification
    assert chain_id.expected_id_steps == 3  # the chain is told apart only by (c), its last
    assert chain_id.p_identified_before_end == 0
    assert chain_id.revealing == {"(c)": 1}
    # clique: (a b d) -> 3, (a d ..) -> 2, (b ..) -> 1, (d ..) -> 1
    assert clique_id.expected_id_steps == Fraction(1 * 3 + 1 * 2 + 4 * 1, 6)
    assert clique_id.p_identified_before_end == Fraction(5, 6)


def test_choice_length_and_identical_goals() -> None:
    nets = [choice(chain("(a)", "(b)"), "(c)"), choice(chain("(a)", "(b)"), "(c)"), step("(a)")]
    got = distinctiveness(_bank(nets))
    assert got.wcd[0][1] == 2 and got.wcd[0][0] == 2
    for gi in got.identification[:2]:  # twins are never told apart
        assert gi.p_identified_before_end == 0 and gi.revealing == {}
        assert gi.expected_length == Fraction(3, 2) and gi.expected_id_steps == Fraction(3, 2)
    assert got.identification[2].expected_id_steps == 1  # (a) alone never differs


def test_single_goal_is_known_at_once() -> None:
    got = distinctiveness(_bank([chain("(a)", "(b)")]))
    assert got.identification[0].expected_id_steps == 0
    assert got.identification[0].p_identified_before_end == 1
    assert got.wcd == ((2,),) and got.wcd_max == 0


def test_state_limit_refuses_with_a_clear_message() -> None:
    nets = [clique(*[f"(s{i})" for i in range(8)]), clique(*[f"(s{i})" for i in range(9)])]
    with pytest.raises(CdpInputError, match="states"):
        distinctiveness(_bank(nets), max_states=50)
    seen = []
    got = distinctiveness(
        _bank(nets), max_states=256, progress=lambda stage, done, total: seen.append((done, total))
    )
    assert got.states == 2**8 and got.wcd_max == 8  # every subset of the shared 8 steps
    assert seen[0] == (0, 9) and seen[-1] == (9, 9)
    # a refusal comes before the limit is overrun, even within one wide level
    wide = [clique(*[f"(s{i})" for i in range(40)]), clique(*[f"(s{i})" for i in range(41)])]
    with pytest.raises(CdpInputError, match="1,000"):
        distinctiveness(_bank(wide), max_states=1000)


def test_kitchen_and_furniture(kitchen, furniture) -> None:
    k = distinctiveness(kitchen.bank)
    assert len(k.goals) == 30 and k.wcd_max >= 10
    for gi in k.identification:
        assert 0 <= gi.expected_id_steps <= gi.expected_length
    f = distinctiveness(furniture.bank)
    chair, stool = f.goals.index("Chair"), f.goals.index("Stool")
    assert f.wcd[chair][stool] == f.wcd_max
    assert set(f.identification[chair].revealing) == {"(fetch backrest)"}


# -- the command -----------------------------------------------------------------------


def _out(capsys, argv):
    code = _run(argv, None)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def test_cli_json_shape(capsys, root) -> None:
    code, out, _ = _out(capsys, ["diagnose", str(root / "domains" / "furniture"), "--json"])
    assert code == 0
    data = json.loads(out)
    assert set(data) >= {
        "goals",
        "wcd",
        "wcd_max",
        "witness",
        "expected_id_steps",
        "p_identified_before_end",
        "revealing_steps",
    }
    n = len(data["goals"])
    wcd = data["wcd"]
    assert all(wcd[i][j] == wcd[j][i] for i in range(n) for j in range(n))
    assert data["witness"]["Chair|Stool"] == [
        "(fetch back_legs)",
        "(fetch front_legs)",
        "(fetch seat)",
    ]
    assert data["expected_id_steps"]["Chair"] == 2.5
    assert data["revealing_steps"]["Chair"] == {"(fetch backrest)": 1.0}


def test_cli_goals_subset_and_report(capsys, root, tmp_path) -> None:
    dom = str(root / "domains" / "kitchen")
    code, out, _ = _out(
        capsys,
        ["diagnose", dom, "--goals", "Plain Oatmeal,Fruit Oatmeal", "--out", str(tmp_path / "d")],
    )
    assert code == 0 and "Plain Oatmeal" in out and "wcd" in out
    assert "never identified before completion" in out
    files = {p.name for p in (tmp_path / "d").iterdir() if not p.name.startswith(".")}
    assert files == {"diagnose.json", "diagnose.md", "wcd_heatmap.png", "id_ratio.png"}
    data = json.loads((tmp_path / "d" / "diagnose.json").read_text())
    assert data["goals"] == ["Plain Oatmeal", "Fruit Oatmeal"]
    assert data["p_identified_before_end"]["Plain Oatmeal"] == 0.0
    # every Markdown table row has as many cells as its header (|g| is escaped)
    md = (tmp_path / "d" / "diagnose.md").read_text()
    cells = [len(re.split(r"(?<!\\)\|", ln)) for ln in md.splitlines() if ln.startswith("|")]
    assert cells and "\\|g\\|" in md
    blocks = [b for b in md.split("\n\n") if b.startswith("|")]
    for block in blocks:
        widths = {len(re.split(r"(?<!\\)\|", ln)) for ln in block.splitlines()}
        assert len(widths) == 1, block


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--goals", "Chair,Sofa"], "Sofa"),
        (["--goals", "Chair,Chair"], "twice"),
        (["--max-states", "0"], "max-states"),
        (["--robot", "pasive"], "passive"),
        (["--samples", "0"], "samples"),
    ],
)
def test_cli_bad_arguments_exit_2_with_one_line(capsys, root, argv, needle) -> None:
    code, out, err = _out(capsys, ["diagnose", str(root / "domains" / "furniture"), *argv])
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and needle in err


def test_cli_state_limit_exit_2_with_exact_only(capsys, root) -> None:
    code, _, err = _out(
        capsys,
        ["diagnose", str(root / "domains" / "kitchen"), "--max-states", "100", "--exact-only"],
    )
    assert code == 2 and len(err.strip().splitlines()) == 1 and "(D, L) states" in err


# -- the Monte Carlo fallback ---------------------------------------------------------


def _assert_covers(mc, exact) -> None:
    """Every 95 % interval of ``mc`` holds the exact value; wcd is a lower bound."""
    assert mc.goals == exact.goals
    n = len(exact.goals)
    for i in range(n):
        assert mc.wcd[i][i] == exact.wcd[i][i]
        for j in range(n):
            assert mc.wcd[i][j] <= exact.wcd[i][j]
    for m, e in zip(mc.identification, exact.identification, strict=True):
        assert m.expected_length == float(e.expected_length)
        assert m.expected_id_steps.contains(float(e.expected_id_steps)), (m, e)
        assert m.p_identified_before_end.contains(float(e.p_identified_before_end)), (m, e)
        assert set(m.revealing) <= set(e.revealing)
        for s, p in e.revealing.items():
            got = m.revealing.get(s)
            assert got.contains(float(p)) if got is not None else p < Fraction(1, 100), s


def test_monte_carlo_intervals_hold_the_exact_values(kitchen, furniture) -> None:
    nets = [
        chain("(a)", "(b)", "(c)"),
        clique("(a)", "(b)", "(d)"),
        choice(chain("(a)", "(d)"), clique("(c)", "(e)")),
    ]
    cases = [
        (_bank(nets), None),
        (furniture.bank, None),
        (
            kitchen.bank,
            [kitchen.bank.index(g) for g in ("Plain Oatmeal", "Fruit Oatmeal", "Berry Smoothie")],
        ),
    ]
    for bank, goals in cases:
        mc = sampled_distinctiveness(bank, np.random.default_rng(7), goals, samples=2000)
        _assert_covers(mc, distinctiveness(bank, goals))
        assert mc.samples == 2000
    # the same generator state gives the same estimates
    a = sampled_distinctiveness(furniture.bank, np.random.default_rng(3), samples=50)
    b = sampled_distinctiveness(furniture.bank, np.random.default_rng(3), samples=50)
    assert a == b


def test_cli_falls_back_to_monte_carlo(capsys, root) -> None:
    dom = str(root / "domains" / "furniture")
    _, out, _ = _out(capsys, ["diagnose", dom, "--json"])
    exact = json.loads(out)
    assert exact["method"] == "exact"
    argv = ["diagnose", dom, "--max-states", "1", "--samples", "3000", "--seed", "5", "--json"]
    code, out, _ = _out(capsys, argv)
    assert code == 0
    mc = json.loads(out)
    assert mc["method"] == "monte-carlo" and mc["samples"] == 3000 and mc["seed"] == 5
    assert mc["wcd_is_lower_bound"] is True and mc["wcd_max"] <= exact["wcd_max"]
    for g in exact["goals"]:
        lo, hi = mc["ci"]["expected_id_steps"][g]
        assert lo <= exact["expected_id_steps"][g] <= hi
        lo, hi = mc["ci"]["p_identified_before_end"][g]
        assert lo <= exact["p_identified_before_end"][g] <= hi
        for s, p in exact["revealing_steps"][g].items():
            lo, hi = mc["ci"]["revealing_steps"][g][s]
            assert lo <= p <= hi
    assert _out(capsys, argv)[1] == out  # same seed, same bytes
    code, text, _ = _out(capsys, argv[:-1])
    assert code == 0 and "MONTE CARLO (3,000 samples per goal, 95 % CI" in text
    assert "lower bound" in text


# -- with a robot ---------------------------------------------------------------------


@pytest.mark.parametrize("method", ["passive", "oracle"])
def test_cli_with_robot_runs(capsys, root, method) -> None:
    code, out, _ = _out(
        capsys,
        [
            "diagnose",
            str(root / "domains" / "furniture"),
            "--robot",
            method,
            "--trials",
            "2",
            "--json",
        ],
    )
    assert code == 0
    data = json.loads(out)
    w = data["with_robot"]
    assert w["method"] == method and w["trials"] == 2 and set(w["goals"]) == set(data["goals"])
    for g, r in w["goals"].items():
        assert r["passive"] == data["expected_id_steps"][g]
        assert all(math.isfinite(r[k]) for k in ("simulated", "se", "difference"))
        assert len(r["t_id"]) == 2
        assert all(1 <= t <= h for t, h in zip(r["t_id"], r["human_steps"], strict=True))
        assert r["difference"] == pytest.approx(r["simulated"] - r["passive"], abs=1e-5)
    code, text, _ = _out(
        capsys,
        ["diagnose", str(root / "domains" / "furniture"), "--robot", method, "--trials", "2"],
    )
    assert code == 0 and f"with robot {method}" in text


def test_oracle_cannot_reveal_a_goal_that_only_its_last_step_reveals(capsys, root) -> None:
    """Plain Oatmeal is a prefix of Fruit Oatmeal until its last step (P(T_id < |g|) = 0).
    The oracle only does the true goal's steps, so the joint sequence stays a prefix of
    a Fruit Oatmeal linearization: the belief keeps both goals until the end, and T_id
    is the human's whole step count in every episode (the passive exact value, |g|, is
    reached only when the human does every step)."""
    code, out, _ = _out(
        capsys,
        [
            "diagnose",
            str(root / "domains" / "kitchen"),
            "--goals",
            "Plain Oatmeal,Fruit Oatmeal",
            "--robot",
            "oracle",
            "--json",
        ],
    )
    assert code == 0
    data = json.loads(out)
    assert data["p_identified_before_end"]["Plain Oatmeal"] == 0.0
    r = data["with_robot"]["goals"]["Plain Oatmeal"]
    assert r["t_id"] == r["human_steps"]
