"""The CC-HTN YAML loader: variants, edits, and located errors."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from brute import language
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import networks

from cdp_symbolic.compiler.compile import Options, compile_domain
from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.htn import Node, NodeKind, chain, check_goals, clique, load_specs, step
from cdp_symbolic.htn.model import MAX_DEPTH
from cdp_symbolic.policies import build_bank, sample_sequence

BASE = """
goals:
  - name: Base
    abstract: true
    condition: "(and (a) (b))"
    htn:
      id: root
      chain:
        - id: prep
          clique: ["(s1)", "(s2)"]
        - "(s3)"
  - name: Plus
    extends: Base
    insert:
      - {into: prep, at: start, nodes: ["(s0)"]}
      - {into: root, at: 1, nodes: [{clique: ["(t1)", "(t2)"], interleave: false, id: tops}]}
    add_condition: "(and (b) (c))"
  - name: Minus
    extends: Plus
    remove: ["(s2)", "(t1)", "(t2)"]
  - name: Same
    extends: Base
"""


def test_variants_compose(tmp_path) -> None:
    f = tmp_path / "g.yaml"
    f.write_text(BASE)
    goals = load_specs(f)
    assert goals.names() == ("Plus", "Minus", "Same")  # abstract bases are not goals
    plus = goals.get("Plus")
    assert plus.steps == ("(s0)", "(s1)", "(s2)", "(t1)", "(t2)", "(s3)")
    assert plus.condition == ((True, "(a)"), (True, "(b)"), (True, "(c)"))
    tops = next(n for n in plus.htn.walk() if n.id == "tops")
    assert tops.kind is NodeKind.CLIQUE and not tops.interleave
    assert goals.get("Minus").steps == ("(s0)", "(s1)", "(s3)")  # the emptied clique is gone
    assert goals.get("Same").steps == ("(s1)", "(s2)", "(s3)")
    assert plus.where.line == 12 and str(plus.where.path) == str(f)


@pytest.mark.parametrize(
    ("text", "line", "needle"),
    [
        ("goals:\n  - name: A\n    extends: B\n  - name: B\n    extends: A\n", 5, "cyclic extends"),
        (
            "goals:\n  - name: A\n    htn: {chain: ['(x)']}\n    remove: ['(x)']\n",
            4,
            "only valid together with extends",
        ),
        ("goals:\n  - name: A\n    htn: {chian: ['(x)']}\n", 3, "did you mean chain"),
        (
            "goals:\n  - name: A\n    htn: {chain: ['(x)']}\n  - name: B\n    extends: A\n"
            "    insert: [{into: nowhere, nodes: ['(y)']}]\n",
            6,
            "no node with id 'nowhere'",
        ),
        ("goals:\n  - name: A\n    htn: {chain: ['(x']}\n", 3, "expected ')'"),
        ("gaols: []\n", 1, "expected a top-level 'goals' list"),
    ],
)
def test_errors_have_file_and_line(tmp_path, text, line, needle) -> None:
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(CdpInputError) as info:
        load_specs(f)
    err = info.value
    assert err.path == f and err.line == line, str(err)
    assert needle in str(err)


# -- the bad-spec corpus: every loader-level case with its message, verbatim ---------

BAD = Path(__file__).parent / "data" / "bad" / "htn"
GOOD = Path(__file__).parent / "data" / "good"

# file -> (line, col, message after "error: "). The other files of the corpus fail in
# the checks against the kitchen's PDDL (SEMANTIC); tests/test_compile.py runs every
# file through cdp-compile (exit 2, one line).
LOADER_CASES: dict[str, tuple[int, int, str]] = {
    "abstract_quoted_true.yaml": (
        3,
        15,
        "abstract: expected a YAML boolean (true or false), found the string 'true'",
    ),
    "abstract_string.yaml": (
        3,
        15,
        "abstract: expected a YAML boolean (true or false), found the string 'yes please'",
    ),
    "alias_bomb.yaml": (
        8,
        12,
        "alias *l4 stands for 61111 YAML nodes and expands the file "
        "past 100000 nodes, the limit for one spec file",
    ),
    "alias_bomb_nodes.yaml": (
        13,
        30,
        "alias *n4 stands for 43333 YAML nodes and expands the "
        "file past 100000 nodes, the limit for one spec file",
    ),
    "alias_recursive.yaml": (
        4,
        42,
        "alias *loop sits inside the node it names: a recursive alias has no finite expansion",
    ),
    "alias_undefined.yaml": (
        5,
        10,
        "undefined alias *salt: expected an anchor &salt earlier in this file",
    ),
    "deep_chains.yaml": (
        4,
        1152,
        "YAML nested deeper than 256 lists and mappings, the limit "
        "for spec files (a network may nest 100 chain/clique/choice)",
    ),
    "duplicate_goal.yaml": (
        4,
        11,
        f"duplicate goal name 'Oats' (first defined at {BAD / 'duplicate_goal.yaml'}:2:11)",
    ),
    "empty_chain.yaml": (4, 14, "empty chain: expected at least one child"),
    "empty_clique.yaml": (6, 19, "empty clique: expected at least one child"),
    "insert_at_huge.yaml": (
        8,
        13,
        "insert at: expected end, start or an index 0..2 ('root' "
        "has 2 children), found the integer 1000000000",
    ),
    "insert_at_negative.yaml": (
        8,
        13,
        "insert at: expected end, start or an index 0..2 "
        "('root' has 2 children), found the integer -1",
    ),
    "insert_at_word.yaml": (
        8,
        13,
        "insert at: expected end, start or an index 0..2 ('root' "
        "has 2 children), found the string 'ned' (did you mean "
        "end?)",
    ),
    "insert_unknown_key.yaml": (
        8,
        9,
        "unknown insert key 'nodse': expected one of into, at, nodes (did you mean nodes?)",
    ),
    "interleave_string.yaml": (
        5,
        19,
        "interleave: expected a YAML boolean (true or false), found the string 'maybe'",
    ),
    "nesting_101.yaml": (
        4,
        910,
        "network nested too deep: expected at most 100 levels of "
        "chain/clique/choice, found a level 101 here",
    ),
    "step_deep_parens.yaml": (
        4,
        19,
        "expected a step like (gather oats), found '" + "(" * 57 + "...'",
    ),
    "unknown_base.yaml": (5, 14, "unknown base goal 'Plain Oat' (did you mean Plain Oats?)"),
    "wrap_at_index.yaml": (7, 53, "wrap at: expected end or start, found the integer 1"),
    "wrap_at_typo.yaml": (
        7,
        53,
        "wrap at: expected end or start, found the string 'strat' (did you mean start?)",
    ),
    "wrap_bad_node.yaml": (
        8,
        17,
        "expected a node: a step string or a mapping with exactly "
        "one of chain/clique/choice (plus optional id, interleave), "
        "found keys ['chian'] (did you mean chain?)",
    ),
    "wrap_id_taken.yaml": (
        7,
        54,
        f"wrap id 'root' is already used (at {BAD / 'wrap_id_taken.yaml'}:3:21): expected a new id",
    ),
    "wrap_interleave_chain.yaml": (7, 49, "interleave is only valid on a clique"),
    "wrap_interleave_string.yaml": (
        7,
        62,
        "interleave: expected a YAML boolean (true or false), found the string 'no'",
    ),
    "wrap_kind_typo.yaml": (
        7,
        16,
        "wrap kind: expected chain, clique or choice, found the "
        "string 'chian' (did you mean chain?)",
    ),
    "wrap_missing_kind.yaml": (7, 9, "a wrap needs 'kind' and 'nodes', found no 'kind'"),
    "wrap_nodes_not_a_list.yaml": (
        7,
        31,
        "expected a list for nodes, found the string '(gather salt)'",
    ),
    "wrap_not_a_list.yaml": (6, 11, "expected a list for wrap, found a mapping"),
    "wrap_too_deep.yaml": (
        8,
        9,
        "network nested too deep: this wrap makes it 101 levels of "
        "chain/clique/choice, expected at most 100",
    ),
    "wrap_unknown_key.yaml": (
        7,
        23,
        "unknown wrap key 'nodse': expected one of kind, nodes, "
        "at, id, interleave (did you mean nodes?)",
    ),
    "wrap_without_extends.yaml": (4, 5, "wrap is only valid together with extends"),
    "yaml_syntax.yaml": (4, 3, "YAML syntax error: expected ',' or ']', but got '-'"),
}
SEMANTIC = {
    "condition_unmet.yaml",
    "no_agent.yaml",
    "not_executable.yaml",
    "step_twice.yaml",
    "unknown_action.yaml",
    "unknown_object.yaml",
    "wrap_step_twice.yaml",
    "wrong_arity.yaml",
    "wrong_type.yaml",
}


def test_corpus_has_every_case() -> None:
    assert sorted(p.name for p in BAD.glob("*.yaml")) == sorted({*LOADER_CASES, *SEMANTIC})


@pytest.mark.parametrize("case", sorted(LOADER_CASES))
def test_bad_spec_message(case: str) -> None:
    line, col, message = LOADER_CASES[case]
    t0 = time.perf_counter()
    with pytest.raises(CdpInputError) as info:
        load_specs(BAD / case)
    assert time.perf_counter() - t0 < 5  # the alias bombs and deep files too
    assert str(info.value) == f"{BAD / case}:{line}:{col}: error: {message}"


@pytest.mark.parametrize("case", sorted(SEMANTIC))
def test_semantic_cases_load(case: str) -> None:
    assert len(load_specs(BAD / case)) >= 1  # their fault is found against the PDDL


def test_a_wrapped_step_twice_points_at_the_wrap(kitchen) -> None:
    goals = load_specs(BAD / "wrap_step_twice.yaml")
    with pytest.raises(CdpInputError) as info:
        check_goals(kitchen.task, goals)
    assert str(info.value) == (
        f"{BAD / 'wrap_step_twice.yaml'}:3:19: error: goal 'More Oats':"
        " step (gather oats) appears twice (first at line 7)"
    )


# -- field rules -----------------------------------------------------------------------


def _one(tmp_path: Path, text: str):
    f = tmp_path / "g.yaml"
    f.write_text(text)
    return load_specs(f)


@pytest.mark.parametrize(
    ("value", "abstract"), [("true", True), ("yes", True), ("false", False), ("off", False)]
)
def test_abstract_takes_yaml_booleans(tmp_path, value, abstract) -> None:
    goals = _one(
        tmp_path,
        f"goals:\n  - name: A\n    abstract: {value}\n"
        "    htn: {chain: ['(x)']}\n  - name: B\n    extends: A\n",
    )
    assert goals.names() == (("B",) if abstract else ("A", "B"))


@pytest.mark.parametrize(
    ("at", "steps"),
    [
        ("start", ("(n)", "(a)", "(b)")),
        ("0", ("(n)", "(a)", "(b)")),
        ("1", ("(a)", "(n)", "(b)")),
        ("2", ("(a)", "(b)", "(n)")),
        ("end", ("(a)", "(b)", "(n)")),
        ("0x1", ("(a)", "(n)", "(b)")),
    ],
)
def test_insert_at_every_valid_position(tmp_path, at, steps) -> None:
    goals = _one(
        tmp_path,
        "goals:\n  - name: A\n    abstract: true\n"
        "    htn: {id: r, chain: ['(a)', '(b)']}\n"
        f"  - name: B\n    extends: A\n    insert: [{{into: r, at: {at}, "
        "nodes: ['(n)']}]\n",
    )
    assert goals.get("B").steps == steps


@pytest.mark.parametrize("at", ["3", "-1", "'1'", "true", "[1]"])
def test_insert_at_out_of_range_names_the_range(tmp_path, at) -> None:
    with pytest.raises(CdpInputError) as info:
        _one(
            tmp_path,
            "goals:\n  - name: A\n    htn: {id: r, chain: ['(a)', '(b)']}\n"
            f"  - name: B\n    extends: A\n    insert: [{{into: r, at: {at}, "
            "nodes: ['(n)']}]\n",
        )
    err = info.value
    assert (err.line, err.col) == (6, 28)
    assert "expected end, start or an index 0..2 ('r' has 2 children), found " in err.message


# -- wrap --------------------------------------------------------------------------------


def _yaml(n: Node) -> object:
    if n.kind is NodeKind.STEP:
        return n.step
    out: dict[str, object] = {n.kind.value: [_yaml(c) for c in n.children]}
    if n.kind is NodeKind.CLIQUE and not n.interleave:
        out["interleave"] = False
    if n.id:
        out["id"] = n.id
    return out


@st.composite
def wraps(draw, max_new: int = 3):
    """A list of wrap entries, as YAML mappings, adding at most ``max_new`` new steps."""
    fresh = iter(f"(w{i})" for i in range(max_new))
    budget = max_new
    out = []
    for _ in range(draw(st.integers(0, 3))):
        k = draw(st.integers(0, budget))
        budget -= k
        entry: dict[str, object] = {
            "kind": draw(st.sampled_from(["chain", "clique", "choice"])),
            "nodes": [next(fresh) for _ in range(k)],
        }
        if k == 2 and draw(st.booleans()):  # one nested composite among the nodes
            entry["nodes"] = [{"clique": entry["nodes"]}]
        at = draw(st.sampled_from([None, "end", "start"]))
        if at:
            entry["at"] = at
        if entry["kind"] == "clique" and draw(st.booleans()):
            entry["interleave"] = draw(st.booleans())
        if draw(st.booleans()):
            entry["id"] = f"wrap{len(out)}"
        out.append(entry)
    return out


def _expected(base: Node, entries: list[dict]) -> Node:
    """The wrapped tree by the definition: kind[T, *nodes] or kind[*nodes, T]."""

    def node(y: object) -> Node:
        if isinstance(y, str):
            return step(y)
        ((kind, kids),) = ((k, v) for k, v in y.items() if k in ("chain", "clique", "choice"))
        return Node(NodeKind(kind), children=tuple(node(c) for c in kids))

    tree = base
    for e in entries:
        nodes = tuple(node(y) for y in e["nodes"])
        kids = (*nodes, tree) if e.get("at") == "start" else (tree, *nodes)
        tree = Node(
            NodeKind(e["kind"]), children=kids, interleave=e.get("interleave", True), id=e.get("id")
        )
    return tree


@settings(max_examples=80, deadline=None)
@given(networks(max_steps=4), wraps())
def test_wrap_counts_match_brute_force(tmp_path_factory, base: Node, entries) -> None:
    f = tmp_path_factory.mktemp("wrap") / "g.yaml"
    spec = {
        "goals": [
            {"name": "Base", "htn": _yaml(base)},
            {"name": "Wrapped", "extends": "Base", "wrap": entries},
        ]
    }
    f.write_text(yaml.safe_dump(spec, sort_keys=False))
    goals = load_specs(f)
    got = goals.get("Wrapped").htn
    want = _expected(base, entries)
    assert got == want
    lang = language(want)
    assert language(got) == lang
    bank = build_bank(goals)
    assert bank["Wrapped"].num_policies == len(lang)
    if all(not e["nodes"] for e in entries):  # one-child composites change no count
        assert bank["Wrapped"].num_policies == bank["Base"].num_policies


def test_wrap_then_insert_into_the_wrap(tmp_path) -> None:
    goals = _one(
        tmp_path,
        "goals:\n  - name: A\n    htn: {chain: ['(a)', '(b)']}\n"
        "  - name: B\n    extends: A\n"
        "    wrap: [{kind: clique, nodes: [], id: outer}]\n"
        "    insert: [{into: outer, nodes: ['(c)']}]\n",
    )
    b = goals.get("B")
    assert b.htn == clique(chain("(a)", "(b)"), "(c)", id="outer")
    assert build_bank(goals)["B"].num_policies == 3 == len(language(b.htn))


def test_painted_stool_is_the_finished_base(tmp_path) -> None:
    """README's example: finished = chain[clique[Stool, (fetch paint)], (apply paint seat)]."""
    goals = load_specs(GOOD / "painted_specs")
    stool, painted = goals.get("Stool"), goals.get("Painted Stool")
    assert painted.htn == chain(clique(stool.htn, "(fetch paint)"), "(apply paint seat)")
    assert painted.condition == (*stool.condition, (True, "(painted seat paint)"))
    bank = build_bank(goals)
    assert bank["Stool"].num_policies == 96
    assert bank["Painted Stool"].num_policies == 96 * 11 == len(language(painted.htn))
    # and it compiles on its domain: every check passes, the manifest has the count
    out = tmp_path / "build"
    rep = compile_domain(GOOD / "painted", out, GOOD / "painted_specs", Options(fd=False))
    assert rep.written
    manifest = json.loads((out / "manifest.json").read_text())
    counts = {g["name"]: g["num_policies"] for g in manifest["goals"]}
    assert counts == {"Stool": "96", "Painted Stool": "1056"}
    assert manifest["checks"]["static"] == "passed"
    assert manifest["checks"]["executable"] == "passed"


def test_readme_anchor_example(kitchen, tmp_path) -> None:
    text = (Path(__file__).resolve().parents[1] / "htn_specs" / "README.md").read_text()
    section = text.split("## YAML anchors and aliases", 1)[1]
    goals = _one(tmp_path, section.split("```yaml\n", 1)[1].split("```", 1)[0])
    water = ("(gather measuring_cup)", "(collect_water measuring_cup)")
    assert goals.get("Water Smoothie").steps == (*water, "(pour water blender)")
    assert goals.get("Porridge").steps == (*water, "(pour water pan)")
    check_goals(kitchen.task, goals)  # real kitchen steps


# -- depth: everything the limit admits works, past it nothing recurses -----------------


def _nest(depth: int) -> Node:
    n = step("(leaf)")
    for i in range(depth):
        kind = (NodeKind.CHAIN, NodeKind.CLIQUE, NodeKind.CHOICE)[i % 3]
        n = Node(
            kind,
            children=(n, step(f"(s{i})")),
            interleave=kind is not NodeKind.CLIQUE or i % 2 == 0,
        )
    return n


def test_the_deepest_network_allowed_compiles_counts_and_samples(tmp_path) -> None:
    net = _nest(MAX_DEPTH)
    f = tmp_path / "deep.yaml"
    f.write_text(yaml.safe_dump({"goals": [{"name": "Deep", "htn": _yaml(net)}]}))
    goals = load_specs(f)
    assert goals.goals[0].htn == net and net.depth() == MAX_DEPTH
    bank = build_bank(goals)["Deep"]
    rng = np.random.default_rng(0)
    seq = sample_sequence(bank, rng)
    assert bank.is_valid(seq) and bank.num_policies >= 1
    done = 0
    for bit in seq:
        assert bit in bank.enabled(done)
        done |= 1 << bit
    assert bank.is_complete(done)


def test_walks_work_at_any_depth() -> None:
    net = _nest(5000)
    assert net.depth() == 5000 and len(net.steps()) == 5001 and net.has_choice()
    assert sum(1 for _ in net.walk()) == 2 * 5000 + 1


def test_long_extends_chains_and_deep_conditions_load(tmp_path) -> None:
    cond = "(and " * 2000 + "(not " * 3001 + "(x)" + ")" * 3001 + ")" * 2000
    lines = [
        "goals:",
        "  - name: G0",
        f'    condition: "{cond}"',
        "    htn: {id: root, chain: ['(s0)']}",
    ]
    for i in range(1, 1000):
        lines += [
            f"  - name: G{i}",
            f"    extends: G{i - 1}",
            f"    insert: [{{into: root, nodes: ['(s{i})']}}]",
        ]
    goals = _one(tmp_path, "\n".join(lines) + "\n")
    last = goals.get("G999")
    assert len(last.steps) == 1000 and last.condition == ((False, "(x)"),)


# -- issue 20: where each condition atom sits, and which goal names are refused --------


def test_each_condition_atom_keeps_its_own_line_and_column(tmp_path) -> None:
    text = (
        "goals:\n"
        "  - name: Base\n"
        "    condition: >-\n"
        "      (and (a x)\n"
        "           (not (b  y)) (C z))\n"
        "    htn: {chain: ['(s1)']}\n"
        "  - name: Plus\n"
        "    extends: Base\n"
        '    add_condition: "(and (a x) (d\n      w))"\n'
    )
    goals = _one(tmp_path, text)
    base, plus = goals.get("Base"), goals.get("Plus")
    assert base.condition == ((True, "(a x)"), (False, "(b y)"), (True, "(c z)"))
    assert [(w.line, w.col) for w in base.condition_where] == [(4, 12), (5, 17), (5, 25)]
    # the variant inherits its base's atoms where they are, and adds its own (a x is kept once)
    assert plus.condition[-1] == (True, "(d w)")
    assert [(w.line, w.col) for w in plus.condition_where] == [(4, 12), (5, 17), (5, 25), (9, 32)]
    assert all(str(w.path) == str(tmp_path / "g.yaml") for w in plus.condition_where)


@pytest.mark.parametrize(
    ("name", "needle"),
    [
        ("''", "expected a goal name, found an empty one"),
        ("'  '", "expected a goal name, found an empty one"),
        ("' Chair'", "starts or ends with a space: expected 'Chair'"),
        ("'Chair '", "starts or ends with a space: expected 'Chair'"),
        ("'Chair,Stool'", "holds a comma"),
        ('"Ch\\nair"', "holds the control character U+000A"),
    ],
)
def test_goal_names_that_cannot_be_selected_are_refused(tmp_path, name, needle) -> None:
    with pytest.raises(CdpInputError) as info:
        _one(tmp_path, f"goals:\n  - name: {name}\n    htn: {{chain: ['(x)']}}\n")
    assert (info.value.line, info.value.col) == (2, 11) and needle in info.value.message


def test_goal_names_with_inner_spaces_and_punctuation_still_load(tmp_path) -> None:
    goals = _one(tmp_path, "goals:\n  - name: Kale & Tomato (v2)\n    htn: {chain: ['(x)']}\n")
    assert goals.names() == ("Kale & Tomato (v2)",)
