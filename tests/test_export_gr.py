"""``cdp export gr`` and ``cdp gr-score``: the benchmark files parse back as ground
actions of the domain, the archives round-trip byte-deterministically, and the
recogniser's exact belief equals brute force on small and random specs."""

from __future__ import annotations

import json
import math
from fractions import Fraction
from itertools import combinations
from pathlib import Path

import numpy as np
import pytest
from brute import language
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import networks

from cdp_symbolic.cli import main
from cdp_symbolic.export.gr import HYPOTHESIS, observe, read_tar, tar_bz2, template
from cdp_symbolic.export.gr_score import belief, count_containing
from cdp_symbolic.htn.model import Goal, GoalSet, chain, choice, clique
from cdp_symbolic.policies.bank import build_bank


def _cli(argv: list[str]) -> int:
    with pytest.raises(SystemExit) as e:
        main(argv)
    return int(e.value.code)


@pytest.fixture(scope="module")
def exported(tmp_path_factory, root) -> Path:
    out = tmp_path_factory.mktemp("gr") / "furniture-gr"
    argv = ["export", "gr", str(root / "domains" / "furniture"), "--out", str(out)]
    assert _cli([*argv, "--noisy", "2", "--per-goal", "3", "--seed", "7"]) == 0
    return out


def _archives(out: Path) -> list[Path]:
    return sorted(out.rglob("*.tar.bz2"))


def _is_subsequence(small: list[str], big: list[str]) -> bool:
    it = iter(big)
    return all(any(x == s for x in it) for s in small)


def test_layout_and_hypotheses(exported, furniture):
    meta = json.loads((exported / "export.json").read_text())
    arcs = _archives(exported)
    # 3 goals x 3 episodes x 5 percentages, and the noisy twins
    assert len(arcs) == 3 * 3 * 5 * 2 == len(meta["problems"])
    assert {a.parent.parent.name for a in arcs} == {"furniture", "furniture-noisy"}
    assert {a.parent.name for a in arcs} == {"10", "30", "50", "70", "100"}
    for arc in arcs:
        files = read_tar(arc.read_bytes())
        assert sorted(files) == [
            "domain.pddl",
            "hyps.dat",
            "obs.dat",
            "real_hyp.dat",
            "template.pddl",
        ]
        hyps = files["hyps.dat"].splitlines()
        assert len(hyps) == 3 and files["real_hyp.dat"].strip() in hyps
        assert files["template.pddl"].count(HYPOTHESIS) == 1
        assert set(meta["hypotheses"]) == set(hyps)


def test_obs_are_ground_actions_of_the_domain_read_by_up(exported, furniture, tmp_path):
    """Each archive's domain.pddl + template (filled with real_hyp) read by UP's reader;
    every obs.dat line is a well-typed ground action of it, and one of our grounding's."""
    from unified_planning.io import PDDLReader

    for arc in _archives(exported)[::7]:
        files = read_tar(arc.read_bytes())
        real = files["real_hyp.dat"].strip()
        problem = files["template.pddl"].replace(HYPOTHESIS, real.replace(",", "\n"))
        (tmp_path / "d.pddl").write_text(files["domain.pddl"])
        (tmp_path / "p.pddl").write_text(problem)
        up = PDDLReader().parse_problem(str(tmp_path / "d.pddl"), str(tmp_path / "p.pddl"))
        objects = {o.name: o for o in up.all_objects}
        for line in files["obs.dat"].splitlines():
            name, *args = line[1:-1].split()
            action = up.action(name)
            assert len(action.parameters) == len(args), line
            for p, a in zip(action.parameters, args, strict=True):
                assert p.type.is_compatible(objects[a].type), line  # a subtype of p
            assert furniture.task.action_index(line) is not None, line


def test_observations_are_an_ordered_ceil_subsample_of_an_executable_plan(exported, furniture):
    meta = json.loads((exported / "export.json").read_text())
    task, bank = furniture.task, furniture.bank
    plans: dict[tuple[str, int], list[str]] = {}
    for p in meta["problems"]:
        if p["observed"] == 100 and not p["noisy"]:
            obs = read_tar((exported / p["archive"]).read_bytes())["obs.dat"].splitlines()
            plans[(p["goal"], p["episode"])] = obs
            state = task.init
            for line in obs:  # the full plan runs in the PDDL and is a linearization
                a = task.actions[task.action_index(line)]
                assert a.applicable(state) and a.agent == "human"
                state = a.apply(state)
            steps = [task.actions[task.action_index(x)].step for x in obs]
            gb = bank[p["goal"]]
            assert gb.is_valid([gb.vocab.index[s] for s in steps])
    for p in meta["problems"]:
        obs = read_tar((exported / p["archive"]).read_bytes())["obs.dat"].splitlines()
        full = plans[(p["goal"], p["episode"])]
        k = math.ceil(p["observed"] * len(full) / 100)
        if p["noisy"]:
            assert k <= len(obs) <= k + 2
            assert all(task.action_index(x) is not None for x in obs)
        else:
            assert len(obs) == k and _is_subsequence(obs, full)


def test_archives_round_trip_and_are_deterministic(exported, root, tmp_path):
    files = {"obs.dat": "(a b)\n", "hyps.dat": "(p),(q)\n", "x/y.pddl": "é\n"}
    assert read_tar(tar_bz2(files)) == files
    assert tar_bz2(files) == tar_bz2(dict(reversed(list(files.items()))))
    again = tmp_path / "again"
    argv = ["export", "gr", str(root / "domains" / "furniture"), "--out", str(again)]
    assert _cli([*argv, "--noisy", "2", "--per-goal", "3", "--seed", "7"]) == 0
    for a in _archives(exported):
        assert (again / a.relative_to(exported)).read_bytes() == a.read_bytes()
    other = tmp_path / "other"
    assert _cli([*argv.copy()[:-1], str(other), "--per-goal", "3", "--seed", "8"]) == 0
    assert any(
        (other / a.relative_to(exported)).read_bytes() != a.read_bytes()
        for a in _archives(exported)
        if "noisy" not in str(a)
    )


def test_template_replaces_only_the_goal():
    text = "; (:goal x)\n(define (problem p) (:domain d)\n (:init (a))\n (:goal (and (a) (b))))\n"
    out = template(text)
    assert out == (
        "; (:goal x)\n(define (problem p) (:domain d)\n (:init (a))\n "
        f"(:goal (and\n{HYPOTHESIS}\n)))\n"
    )


def test_observe_is_uniform_and_ordered():
    rng = np.random.default_rng(0)
    n, k, trials = 7, 3, 7000
    hits = np.zeros(n)
    for _ in range(trials):
        idx = observe(n, 40, rng)  # ceil(0.4 * 7) = 3
        assert len(idx) == k and idx == sorted(set(idx))
        hits[idx] += 1
    expected = trials * k / n
    chi2 = float(((hits - expected) ** 2 / expected).sum())
    assert chi2 < 22.5  # chi-square, 6 degrees of freedom, p = 0.001


def _brute_weight(lang: set[tuple[str, ...]], obs: list[str], pct: int | None) -> Fraction:
    w = Fraction(0)
    for seq in lang:
        if pct is not None and math.ceil(pct * len(seq) / 100) != len(obs):
            continue
        if _is_subsequence(obs, list(seq)):
            w += Fraction(1, math.comb(len(seq), len(obs)))
    return w / len(lang)


def _check_against_brute(
    goals: list[Goal], obs: list[str], pct: int | None, noise: int = 0
) -> None:
    bank = build_bank(GoalSet(tuple(goals)))
    langs = [language(g.htn) for g in goals]
    for gb, lang in zip(bank.goals, langs, strict=True):
        assert gb.num_policies == len(lang)
        bits = [gb.vocab.index[s] for s in obs]
        by_len = count_containing(gb, bits)
        want: dict[int, int] = {}
        for seq in lang:
            if _is_subsequence(obs, list(seq)):
                want[len(seq)] = want.get(len(seq), 0) + 1
        assert by_len == want
    got = belief(
        bank, list(range(len(goals))), [bank.vocab.index[s] for s in obs], pct, noise=noise
    )
    k = min(noise, len(obs))
    weights = [
        sum(
            (
                _brute_weight(lang, [o for i, o in enumerate(obs) if i not in drop], pct)
                for drop in combinations(range(len(obs)), k)
            ),
            Fraction(0),
        )
        for lang in langs
    ]
    z = sum(weights)
    if z == 0:
        assert not got.explained and set(got.probs) == {Fraction(1, len(goals))}
    else:
        assert got.explained and got.probs == tuple(w / z for w in weights)
    assert got.method == "exact"


def test_belief_equals_brute_force_on_a_small_spec():
    goals = [
        Goal("A", chain(clique("(a)", "(b)"), choice("(c)", chain("(d)", "(e)")))),
        Goal("B", clique("(a)", "(d)", choice("(e)", chain("(c)", "(f)")), interleave=False)),
        Goal("C", clique(chain("(b)", "(a)"), "(c)", "(f)")),
    ]
    alphabet = ["(a)", "(b)", "(c)", "(d)", "(e)", "(f)"]
    for k in range(0, 4):
        for obs in combinations(alphabet, k):
            for order in (list(obs), list(reversed(obs))):
                for pct in (None, 30, 50, 100):
                    _check_against_brute(goals, order, pct)
                    _check_against_brute(goals, order, pct, noise=1)


@settings(max_examples=40, deadline=None)
@given(networks(max_steps=6), networks(max_steps=6), st.data())
def test_belief_equals_brute_force_on_random_specs(a, b, data):
    goals = [Goal("A", a), Goal("B", b)]
    lang = sorted(language(a))
    seq = data.draw(st.sampled_from(lang))
    pct = data.draw(st.sampled_from([None, 10, 30, 50, 70, 100]))
    k = math.ceil((pct or 50) * len(seq) / 100)
    idx = sorted(data.draw(st.sets(st.integers(0, len(seq) - 1), min_size=k, max_size=k)))
    obs = [seq[i] for i in idx]
    noise = data.draw(st.integers(0, 2))
    steps = sorted(set(language_steps(a)) | set(language_steps(b)))
    for _ in range(noise):  # inserted observations: any step, anywhere
        obs.insert(data.draw(st.integers(0, len(obs))), data.draw(st.sampled_from(steps)))
    _check_against_brute(goals, obs, pct, noise)


def language_steps(n) -> tuple[str, ...]:
    return n.steps()


def test_noise_subsets_are_bounded(furniture):
    from cdp_symbolic.errors import CdpInputError
    from cdp_symbolic.export.gr_score import MAX_NOISE_SUBSETS

    n = next(n for n in range(2, 200) if math.comb(n, n // 2) > MAX_NOISE_SUBSETS)
    with pytest.raises(CdpInputError, match="noise observations"):
        belief(furniture.bank, [0, 1, 2], [-1] * n, None, noise=n // 2)


def test_monte_carlo_fallback_is_named(furniture):
    bank = furniture.bank
    gb = bank["Table"]
    obs = [gb.vocab.index["(fetch tabletop)"]]
    exact = belief(bank, [0, 1, 2], obs, None)
    est = belief(bank, [0, 1, 2], obs, None, max_states=1)
    assert exact.method == "exact" and est.method == "monte-carlo"
    assert exact.probs == (0, 0, 1) and est.probs == (0, 0, 1)


def test_gr_score_cli(exported, capsys):
    assert _cli(["gr-score", str(exported), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["method"] == "exact" and data["archives"] == 90
    rows = {(r["noisy"], r["observed"]): r for r in data["rows"]}
    assert set(rows) == {(n, p) for n in (False, True) for p in (10, 30, 50, 70, 100)}
    full = rows[(False, 100)]
    # the whole plan observed: the exact belief is the Bayes filter's, the goal is known
    assert full["top1"] == full["in_set"] == full["p_real"] == 1.0
    assert all(r["in_set"] == 1.0 for (noisy, _), r in rows.items() if not noisy)
    assert _cli(["gr-score", str(exported)]) == 0
    assert "top-1" in capsys.readouterr().out


def test_broken_archive_exit_2(exported, tmp_path, capsys):
    bad = tmp_path / "bad"
    (bad / "furniture" / "10").mkdir(parents=True)
    (bad / "export.json").write_bytes((exported / "export.json").read_bytes())
    (bad / "furniture" / "10" / "x.tar.bz2").write_bytes(b"not an archive")
    assert _cli(["gr-score", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "x.tar.bz2" in err and "Traceback" not in err


def test_bad_inputs_exit_2(tmp_path, root, capsys):
    furn = str(root / "domains" / "furniture")
    assert _cli(["export", "gr", furn, "--out", str(tmp_path / "a"), "--observed", "0,50"]) == 2
    assert "--observed" in capsys.readouterr().err
    assert _cli(["export", "gr", furn, "--out", str(tmp_path / "a"), "--noisy", "-1"]) == 2
    assert _cli(["gr-score", str(tmp_path)]) == 2
    assert "export.json" in capsys.readouterr().err
    assert not (tmp_path / "a").exists()
