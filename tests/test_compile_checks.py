"""Compile checks that name their cause (issue 11 items 1, 2, 4; issue 12 item 5).

The vectorised CDP table against the one-state path, bit for bit; errors that name
the unmet atoms at the step's line; pddlgym's dropped actions as a check line; the
static dead-end proof.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from cdp_symbolic.artifacts import dumps
from cdp_symbolic.compiler.compile import Options, compile_domain
from cdp_symbolic.compiler.table_job import table_json
from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.inference.cdp import History, score
from cdp_symbolic.inference.precompute import (
    CdpTable,
    agnostic_scores,
    reachable_rows,
    vectorisable,
)
from cdp_symbolic.policies.checks import MAX_LINES
from cdp_symbolic.policies.deadends import check_dead_ends, monotone_violation

BAD = Path(__file__).parent / "data" / "bad"


def _compile_error(root: Path, spec: Path, tmp_path: Path) -> CdpInputError:
    with pytest.raises(CdpInputError) as err:
        compile_domain(root / "domains" / "kitchen", tmp_path / "o", spec, Options(fd=False))
    assert not (tmp_path / "o").exists()
    return err.value


def test_vectorised_table_equals_the_one_state_path_bit_for_bit(kitchen, furniture) -> None:
    assert vectorisable(kitchen.bank, "tv") and not vectorisable(kitchen.bank, "js")
    assert not vectorisable(furniture.bank, "tv")  # choices: the one-state path
    dom = kitchen
    rows = reachable_rows(dom.bank, 150_000)
    assert rows is not None
    done = rows.done_sets()
    assert done == sorted(set(done))
    vals = agnostic_scores(dom.bank, rows, "tv")
    step = len(done) // 3000  # 3,000 of the kitchen's 100,319 states
    for d, v in list(zip(done, vals.tolist(), strict=True))[::step]:
        assert v == score(dom.bank, d, None, "tv", History.AGNOSTIC), dom.bank.vocab.names(d)
    l1 = agnostic_scores(dom.bank, rows, "l1")
    assert np.array_equal(l1, 2.0 * vals)


def test_table_json_is_the_generic_encoders_bytes(furniture) -> None:
    rows = reachable_rows(furniture.bank, 150_000)
    scores = {d: score(furniture.bank, d, None, "tv", History.AGNOSTIC) for d in rows.done_sets()}
    table = CdpTable("tv", 1.5, True, scores)
    ref = dumps(
        {
            "divergence": "tv",
            "theta": 1.5,
            "exact": True,
            "states": [
                [furniture.bank.vocab.names(d), round(m, 12)] for d, m in sorted(scores.items())
            ],
        }
    )
    assert table_json(table, furniture.bank) == ref
    assert table_json(CdpTable("tv", 0.0, True, {}), furniture.bank) == dumps(
        {"divergence": "tv", "theta": 0.0, "exact": True, "states": []}
    )


def test_rerun_with_unchanged_inputs_stops_before_parsing(tmp_path, root) -> None:
    out = tmp_path / "f"
    first = compile_domain(root / "domains" / "furniture", out, opts=Options(fd=False))
    again = compile_domain(root / "domains" / "furniture", out, opts=Options(fd=False))
    assert first.written and not again.written
    assert list(again.manifest["timings"]) == ["unchanged?"]
    assert {k: v for k, v in again.manifest.items() if k != "timings"} == {
        k: v for k, v in first.manifest.items() if k != "timings"
    }


def test_not_applicable_names_step_atoms_and_the_steps_line(tmp_path, root) -> None:
    spec = BAD / "htn" / "not_executable.yaml"
    err = _compile_error(root, spec, tmp_path)
    assert "(pour yogurt glass)" in err.message
    assert "unmet precondition (at-workspace glass), (at-workspace yogurt)" in err.message
    line = next(
        i for i, t in enumerate(spec.read_text().splitlines(), 1) if "(pour yogurt glass)" in t
    )
    assert (Path(err.path), err.line) == (spec, line)


def test_condition_not_satisfied_names_the_unmet_atoms(tmp_path, root) -> None:
    spec = BAD / "htn" / "condition_unmet.yaml"
    err = _compile_error(root, spec, tmp_path)
    assert "goal condition not satisfied" in err.message
    assert "unmet (at-workspace salt)" in err.message
    assert "(at-workspace oats)" not in err.message.split("unmet")[1]  # that one holds
    lines = spec.read_text().splitlines()
    # the error points at the `condition:` line, not at the goal's name
    assert "condition:" in lines[err.line - 1]


def test_many_failing_goals_give_one_line_each_then_a_count(tmp_path, root) -> None:
    spec = BAD / "htn_many" / "seven_failures.yaml"
    err = _compile_error(root, spec, tmp_path)
    lines = str(err).splitlines()
    assert len(lines) == MAX_LINES + 1 and lines[-1] == "and 2 more failing goals"
    for k, (text, item) in enumerate(
        zip(lines, ["oats", "salt", "sugar", "nuts", "apple"], strict=False)
    ):
        # each line points at its goal's `condition:` line (the goal's name is one above)
        assert re.match(rf"{re.escape(str(spec))}:{3 + 5 * k}:\d+: error: ", text), text
        assert f"unmet (in {item} pan)" in text


def _overlapping_furniture(tmp_path: Path, step: str | None) -> tuple[Path, Path]:
    """The furniture domain with ``board - part``: (attach seat seat) now grounds."""
    dom = tmp_path / "domains" / "furn"
    shutil.copytree(Path(__file__).parents[1] / "domains" / "furniture", dom)
    text = (dom / "domain.pddl").read_text()
    text = text.replace("part board tool - item", "part tool - item\n    board - part")
    (dom / "domain.pddl").write_text(text)
    spec = tmp_path / "spec.yaml"
    steps = ['"(fetch seat)"', '"(fetch front_legs)"', '"(attach front_legs seat)"']
    if step:
        steps.append(f'"{step}"')
    spec.write_text(
        "goals:\n  - name: Seat\n    htn:\n      chain:\n"
        + "".join(f"        - {s}\n" for s in steps)
    )
    return dom, spec


def test_pddlgym_overlap_warns_when_no_spec_uses_it(tmp_path) -> None:
    dom, spec = _overlapping_furniture(tmp_path, None)
    rep = compile_domain(dom, tmp_path / "o", spec, Options(fd=False))
    line = rep.manifest["checks"]["pddlgym"]
    assert line.startswith("warning: 1 schemas with overlapping parameter types (attach)")
    assert any("?p - part and ?b - board" in w and "(attach seat seat)" in w for w in rep.warnings)


def test_pddlgym_overlap_refused_where_a_spec_uses_it(tmp_path) -> None:
    dom, spec = _overlapping_furniture(tmp_path, "(attach seat seat)")
    with pytest.raises(CdpInputError) as err:
        compile_domain(dom, tmp_path / "o", spec, Options(fd=False))
    assert (Path(err.value.path), err.value.line) == (spec, 8)
    assert "step (attach seat seat) repeats an argument" in err.value.message


def test_dead_ends_are_proved_on_kitchen_and_furniture(kitchen, furniture) -> None:
    for dom in (kitchen, furniture):
        res = check_dead_ends(dom.task, dom.bank, np.random.default_rng(0), 5)
        assert res.describe() == "proved" and not res.sampled
        assert len(res.proved) == len(dom.bank)


def test_a_deleting_action_is_searched_and_its_dead_end_found(tmp_path) -> None:
    # fetch now also clears the bench of the part it is attached with: not monotone.
    # 20 samples passed this (issue 20); the exhaustive search finds the shortest dead
    # end: the robot attaches the back legs, the seat leaves the bench.
    dom, spec = _overlapping_furniture(tmp_path, None)
    text = (
        (dom / "domain.pddl")
        .read_text()
        .replace("part tool - item\n    board - part", "part board tool - item")
    )
    text = text.replace("(and (attached ?p ?b)))", "(and (attached ?p ?b) (not (at-bench ?b))))")
    (dom / "domain.pddl").write_text(text)
    from cdp_symbolic.compiler.pipeline import load

    d = load(dom, spec)
    why = monotone_violation(d.task)
    assert why is not None and "deletes (at-bench" in why
    res = check_dead_ends(d.task, d.bank, np.random.default_rng(0), 20)
    assert res.proved == () and res.uncovered == (("Seat", why),) and res.sampled == ()
    (fail,) = res.failures
    assert fail.exact and fail.step == "(attach front_legs seat)"
    assert fail.counterexample == (
        ("human", "(fetch seat)"),
        ("robot", "(fetch back_legs)"),
        ("human", "(fetch front_legs)"),
        ("robot", "(attach back_legs seat)"),
        ("human", "(attach front_legs seat)"),
    )
    assert fail.unmet == ("(at-bench seat)",)
    with pytest.raises(CdpInputError) as err:
        compile_domain(dom, tmp_path / "o", spec, Options(fd=False))
    assert (Path(err.value.path), err.value.line) == (spec, 7)  # the step's line
    assert "dead end: step not applicable: (attach front_legs seat) for human" in str(err.value)


def test_kitchen_manifest_says_proved(tmp_path, root) -> None:
    m = compile_domain(root / "domains" / "furniture", tmp_path / "f", opts=Options(fd=False))
    assert m.manifest["checks"]["dead_ends"] == "proved"
    assert m.manifest["checks"]["pddlgym"] == "compatible"
    assert json.loads((tmp_path / "f" / "manifest.json").read_text()) == m.manifest


def test_an_unmet_add_condition_points_at_its_own_line(tmp_path, root) -> None:
    spec = tmp_path / "variant.yaml"
    spec.write_text(
        "goals:\n"
        "  - name: Oats\n"
        '    condition: "(and (at-workspace oats))"\n'
        "    htn:\n"
        "      chain:\n"
        '        - "(gather oats)"\n'
        "  - name: Oats and salt\n"
        "    extends: Oats\n"
        '    add_condition: "(and (at-workspace salt))"\n'
    )
    err = _compile_error(root, spec, tmp_path)
    assert "unmet (at-workspace salt)" in err.message
    assert err.line == 9 and "add_condition:" in spec.read_text().splitlines()[err.line - 1]


def test_the_manifest_carries_the_cheap_distinctiveness(tmp_path, root, furniture) -> None:
    from cdp_symbolic.inference.distinct import distinctiveness

    rep = compile_domain(root / "domains" / "furniture", tmp_path / "o", None, Options(fd=False))
    d = rep.manifest["distinctiveness"]
    exact = distinctiveness(furniture.bank)
    assert d["wcd_max"] == exact.wcd_max == 3
    first = d["most_ambiguous"][0]
    assert first["goals"] == ["Chair", "Stool"] and first["wcd"] == 3
    assert len(first["witness"]) == 3
