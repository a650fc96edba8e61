"""The PDDL reader: the bad-input corpus fails with a location, good domains load."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from cdp_symbolic.errors import CdpInputError, UnsupportedError
from cdp_symbolic.pddl import PddlModel, load_domain, problem_files, read_pddl

REPO = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"
BAD = DATA / "bad" / "pddl"
MINI = DATA / "good" / "mini"

# case -> (file at fault, expected line or None, words the message must contain)
BAD_CASES: dict[str, tuple[str | None, int | None, tuple[str, ...]]] = {
    "missing_paren": ("domain.pddl", 17, ("(and", "never closed", "expected ')'")),
    "undeclared_predicate": (
        "domain.pddl",
        22,
        ("undeclared predicate", "on-countr", "did you mean on-counter"),
    ),
    "wrong_arity": ("domain.pddl", 27, ("hand-free/1", "2 arguments", "action blend")),
    "unknown_type": ("domain.pddl", 26, ("unknown type", "contaner", "did you mean container")),
    "two_agents": ("domain.pddl", 25, ("hand-over", "agent parameters", "?giver", "?taker")),
    "unsupported_when": ("domain.pddl", 28, ("conditional effects", "when", "action blend")),
    "empty_file": ("domain.pddl", None, ("empty",)),
    "missing_problem": (None, None, ("no problem file",)),
    "non_utf8": ("domain.pddl", 3, ("UTF-8", "0xe9")),
    "deep_nesting": ("domain.pddl", 28, ("nested more than 32",)),
    "no_agent": (
        "domain.pddl",
        25,
        ("action wash", "no parameter of type agent (?c - container)", "exactly one agent"),
    ),
    "zero_params": ("domain.pddl", 25, ("action tidy", "no parameters", "exactly one agent")),
    "unsupported_requirement": (
        "domain.pddl",
        4,
        (
            "unsupported requirement :conditional-effects",
            "honours only :strips :typing :negative-preconditions :equality :action-costs",
        ),
    ),
}


def _pddlgym_dir() -> Path:
    spec = importlib.util.find_spec("pddlgym")  # located, not imported: no gym notices
    assert spec is not None and spec.submodule_search_locations
    return Path(next(iter(spec.submodule_search_locations))) / "pddl"


def test_corpus_has_every_case() -> None:
    assert sorted(p.name for p in BAD.iterdir() if p.is_dir()) == sorted(BAD_CASES)


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_bad_case_fails_with_location(case: str) -> None:
    culprit, line, words = BAD_CASES[case]
    with pytest.raises(CdpInputError) as info:
        load_domain(BAD / case)
    err = info.value
    text = str(err)
    expected_path = BAD / case / culprit if culprit else BAD / case
    assert Path(err.path) == expected_path  # type: ignore[arg-type]
    assert text.startswith(str(expected_path))
    assert err.line == line
    if line is not None:
        assert text.startswith(f"{expected_path}:{line}:{err.col}: ")
    for word in words:
        assert word in text, (word, text)
    assert "\n" not in text


def test_unsupported_is_its_own_class() -> None:
    with pytest.raises(UnsupportedError):
        load_domain(BAD / "unsupported_when")


def test_two_agents_column_and_trail() -> None:
    with pytest.raises(CdpInputError) as info:
        load_domain(BAD / "two_agents")
    assert info.value.trail == ("action hand-over", "parameters")
    assert "?giver at 26:" in str(info.value) and "?taker at 27:" in str(info.value)


def test_zero_byte_file_is_empty(tmp_path: Path) -> None:
    (tmp_path / "domain.pddl").write_bytes(b"")
    (tmp_path / "problem.pddl").write_text((MINI / "problem.pddl").read_text())
    with pytest.raises(CdpInputError, match="empty"):
        load_domain(tmp_path)


def test_mini_loads() -> None:
    model = load_domain(MINI)
    assert isinstance(model, PddlModel)
    assert model.domain_path == MINI / "domain.pddl"
    assert model.problem_path == MINI / "problem.pddl"
    assert model.domain_text == (MINI / "domain.pddl").read_text()
    problem = model.problem
    assert {a.name for a in problem.actions} == {"pick", "pour", "blend"}
    assert {o.name for o in problem.all_objects} >= {"human", "robot", "blender", "bowl"}
    assert {o.name for o in problem.all_objects if o.type.name == "agent"} == {"human", "robot"}
    assert problem.kind.has_negative_conditions() and problem.kind.has_equalities()
    assert problem.kind.has_hierarchical_typing()


def test_reading_leaves_up_environment_as_it_was() -> None:
    from unified_planning.environment import get_environment

    env = get_environment()
    before = env.error_used_name
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_domain(MINI)
        read_pddl(_pddlgym_dir() / "blocks.pddl", _pddlgym_dir() / "blocks" / "problem1.pddl")
    assert env.error_used_name == before
    assert env.credits_stream is None


def test_import_is_cheap() -> None:
    code = "import sys, cdp_symbolic.pddl; print('unified_planning' in sys.modules)"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, check=True
    )
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize(
    ("domain", "problem", "actions"),
    [
        ("blocks", "blocks/problem1.pddl", 4),
        ("gripper", "gripper/prob01.pddl", 3),
        ("depot", "depot/pfile1.pddl", 5),
        ("hanoi", "hanoi/problem0.pddl", 1),
        ("easygripper", None, 3),
        ("manylogistics", "manylogistics/problem0.pddl", 6),
    ],
)
def test_pddlgym_domains_load(domain: str, problem: str | None, actions: int) -> None:
    root = _pddlgym_dir()
    if problem is None:
        problem = str(sorted((root / domain).glob("*.pddl"))[0].relative_to(root))
    model = read_pddl(root / f"{domain}.pddl", root / problem)
    assert len(model.problem.actions) == actions
    assert model.problem.goals


def test_pddlgym_out_of_fragment_refused() -> None:
    root = _pddlgym_dir()
    cases = {
        "derivedblocks": "derived predicates",
        "quantifiedblocks": "forall",
        "explodingblocks": "probabilistic",
    }
    for name, word in cases.items():
        problem = sorted((root / name).glob("*.pddl"))[0] if (root / name).is_dir() else None
        problem = problem or sorted((root / f"{name}_test").glob("*.pddl"))[0]
        with pytest.raises(UnsupportedError, match=word):
            read_pddl(root / f"{name}.pddl", problem)


def test_problem_files_and_choice(tmp_path: Path) -> None:
    (tmp_path / "domain.pddl").write_text((MINI / "domain.pddl").read_text())
    (tmp_path / "problems").mkdir()
    for stem in ("hard", "easy"):
        (tmp_path / "problems" / f"{stem}.pddl").write_text((MINI / "problem.pddl").read_text())
    assert problem_files(tmp_path) == [
        tmp_path / "problems" / "easy.pddl",
        tmp_path / "problems" / "hard.pddl",
    ]
    assert load_domain(tmp_path).problem_path.name == "easy.pddl"
    assert load_domain(tmp_path, "hard").problem_path.name == "hard.pddl"
    assert load_domain(tmp_path, "hard.pddl").problem_path.name == "hard.pddl"
    with pytest.raises(CdpInputError, match="did you mean hard") as info:
        load_domain(tmp_path, "hadr")
    assert Path(info.value.path) == tmp_path  # type: ignore[arg-type]
    with pytest.raises(CdpInputError, match="available: easy, hard"):
        load_domain(tmp_path, "medium")
    (tmp_path / "problem.pddl").write_text((MINI / "problem.pddl").read_text())
    assert problem_files(tmp_path)[0] == tmp_path / "problem.pddl"


def test_missing_folder_and_domain(tmp_path: Path) -> None:
    with pytest.raises(CdpInputError, match="not found"):
        problem_files(tmp_path / "nowhere")
    with pytest.raises(CdpInputError, match="no domain.pddl"):
        problem_files(tmp_path)


def _variant(tmp_path: Path, domain: str | None = None, problem: str | None = None) -> Path:
    (tmp_path / "domain.pddl").write_text(domain or (MINI / "domain.pddl").read_text())
    (tmp_path / "problem.pddl").write_text(problem or (MINI / "problem.pddl").read_text())
    return tmp_path


@pytest.mark.parametrize(
    ("old", "new", "where", "words"),
    [
        ("(on-counter bowl)", "(on-counter bwl)", "problem.pddl:10:", ("unknown object", "bowl")),
        ("(blended blender)", "(blended)", "problem.pddl:11:", ("blended/1", "0 arguments")),
        ("(:domain mini-kitchen)", "(:domain other)", "problem.pddl:2:", ("other",)),
        ("bowl - container", "bowl - contaner", "problem.pddl:6:", ("unknown type",)),
        ("bowl - container", "bowl yogurt - container", "problem.pddl:6:", ("declared twice",)),
    ],
)
def test_problem_defects(
    tmp_path: Path, old: str, new: str, where: str, words: tuple[str, ...]
) -> None:
    text = (MINI / "problem.pddl").read_text()
    assert text.count(old) == 1
    folder = _variant(tmp_path, problem=text.replace(old, new))
    with pytest.raises(CdpInputError) as info:
        load_domain(folder)
    assert where in str(info.value)
    for word in words:
        assert word in str(info.value)


@pytest.mark.parametrize(
    ("old", "new", "words"),
    [
        ("(hand-free ?a) (not (blended", "(or (hand-free ?a)) (not (blended", ("disjunctive",)),
        (
            "(hand-free ?a) (not (blended",
            "(exists (?x - item) (on-counter ?x)) (not (blended",
            ("exists",),
        ),
        (
            "(hand-free ?a) (not (blended",
            "(not (and (hand-free ?a))) (not (blended",
            ("negated compound",),
        ),
        (":effect (blended ?c)))", ":effect (forall (?x - item) (blended ?c))))", ("forall",)),
        ("(:action blend", "(:durative-action blend", ("durative",)),
        (":negative-preconditions", ":negative-preconditions :derived-predicates", ("derived",)),
        (
            "(:action pick",
            "(:functions (level ?c - container))\n  (:action pick",
            ("numeric fluents",),
        ),
        (
            ":effect (blended ?c)))",
            ":effect (and (blended ?c) (increase (level ?c) 1))))",
            ("numeric effects",),
        ),
    ],
)
def test_unsupported_constructs(tmp_path: Path, old: str, new: str, words: tuple[str, ...]) -> None:
    text = (MINI / "domain.pddl").read_text()
    assert text.count(old) == 1
    folder = _variant(tmp_path, domain=text.replace(old, new))
    with pytest.raises(UnsupportedError) as info:
        load_domain(folder)
    line = text.replace(old, new)[: text.index(old)].count("\n") + 1
    assert f"domain.pddl:{line}:" in str(info.value)
    for word in words:
        assert word in str(info.value)


def _with_costs(cost_of_blend: str) -> str:
    domain = (MINI / "domain.pddl").read_text()
    edits = [
        ("(not (on-counter ?i))))", "(not (on-counter ?i)) (increase (total-cost) 1)))"),
        ("(not (holding ?a ?i))))", "(not (holding ?a ?i)) (increase (total-cost) 1)))"),
        (
            ":effect (blended ?c)))",
            f":effect (and (blended ?c) (increase (total-cost) {cost_of_blend}))))",
        ),
        ("(:action pick", "(:functions (total-cost) - number)\n  (:action pick"),
    ]
    for old, new in edits:
        assert domain.count(old) == 1, old
        domain = domain.replace(old, new)
    return domain


def test_unit_action_costs_are_plan_length(tmp_path: Path) -> None:
    problem = (MINI / "problem.pddl").read_text().rstrip()[:-1]
    problem = problem.replace("(:init", "(:init (= (total-cost) 0)")
    problem += "\n  (:metric minimize (total-cost)))\n"
    model = load_domain(_variant(tmp_path, _with_costs("1"), problem))
    (metric,) = model.problem.quality_metrics
    # UP 1.3 never turns unit costs into plan length: they stay action costs of 1
    assert model.problem.kind.has_actions_cost()
    assert {str(metric.get_action_cost(a)) for a in model.problem.actions} == {"1"}
    with pytest.raises(UnsupportedError, match="other than 1"):
        load_domain(_variant(tmp_path, _with_costs("2"), problem))
    with pytest.raises(UnsupportedError, match="total-cost"):  # costs, but no metric
        load_domain(_variant(tmp_path, _with_costs("1")))


def test_syntax_errors_point_at_the_paren(tmp_path: Path) -> None:
    text = (MINI / "domain.pddl").read_text()
    with pytest.raises(CdpInputError, match=r"domain\.pddl:2:1: .*'\(define' is never closed"):
        load_domain(_variant(tmp_path, domain=text.rstrip()[:-1]))
    extra = text.replace("(not (on-counter ?i))))", "(not (on-counter ?i)))))")
    with pytest.raises(CdpInputError, match="one '\\)' too many"):
        load_domain(_variant(tmp_path, domain=extra))
    section = text.replace("(not (on-counter ?i))))", "(not (on-counter ?i)))")
    with pytest.raises(CdpInputError, match=r"domain\.pddl:15:3: .*'\(:action pick' is never"):
        load_domain(_variant(tmp_path, domain=section))


@pytest.mark.parametrize("command", ["ground", "compile"])
@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_cli_reports_bad_input(case: str, command: str) -> None:
    folder = BAD / case
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    out = subprocess.run(
        [sys.executable, "-m", "cdp_symbolic.cli", command, str(folder)],
        capture_output=True,
        text=True,
        cwd=REPO,
        env=env,
        timeout=300,
    )
    assert out.returncode == 2, out.stderr
    assert "Traceback" not in out.stderr + out.stdout
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, out.stderr
    assert str(folder) in lines[0]


@pytest.mark.parametrize(
    ("file", "old", "new", "words"),
    [
        (
            "domain",
            ":parameters (?i - item ?a - agent)\n    :precondition (and (on-counter",
            ":precondition (and (on-counter",
            ("expected ':parameters",),
        ),
        (
            "domain",
            ":precondition (and (= ?c blender) (hand-free ?a) (not (blended ?c)))\n"
            "    :effect (blended ?c)",
            ":effect (blended ?c)\n    :precondition (and (= ?c blender)"
            " (hand-free ?a) (not (blended ?c)))",
            ("out of place",),
        ),
        (
            "domain",
            "(:constants blender - container)",
            "(:constants 9lives - container)",
            ("not a valid PDDL name",),
        ),
        (
            "domain",
            "(:constants blender - container)",
            "(:constants blender - container)\n  (:types spare)",
            ("must come before",),
        ),
        (
            "problem",
            "bowl - container)",
            "bowl - container\n    hand-free - item)",
            ("name of a predicate",),
        ),
        ("problem", "(:goal", "(:goal (on-counter bowl))\n  (:goal", ("appears twice",)),
    ],
)
def test_structure_defects(
    tmp_path: Path, file: str, old: str, new: str, words: tuple[str, ...]
) -> None:
    text = (MINI / f"{file}.pddl").read_text()
    assert text.count(old) == 1, old
    folder = _variant(tmp_path, **{file: text.replace(old, new)})
    with pytest.raises(CdpInputError) as info:
        load_domain(folder)
    assert str(info.value).startswith(str(folder / f"{file}.pddl"))
    assert info.value.line is not None
    for word in words:
        assert word in str(info.value)


def test_glued_type_dash_is_read_as_up_reads_it(tmp_path: Path) -> None:
    text = (MINI / "domain.pddl").read_text()
    glued = text.replace("(?i - item ?a - agent)", "(?i -item ?a -agent)")
    model = load_domain(_variant(tmp_path, domain=glued))
    pick = model.problem.action("pick")
    assert [p.type.name for p in pick.parameters] == ["item", "agent"]


@pytest.mark.parametrize(
    ("check", "file", "old", "new"),
    [
        ("check_domain", "domain", "(on-counter ?c) (not", "(on-countr ?c) (not"),
        ("check_problem", "problem", "(on-counter bowl)", "(on-counter bwl)"),
    ],
)
def test_errors_unified_planning_finds_are_mapped(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, check: str, file: str, old: str, new: str
) -> None:
    """With our own check switched off, UP's error still comes out located, in the right file."""
    import cdp_symbolic.pddl.reader as reader

    monkeypatch.setattr(reader, check, lambda *args: None)
    text = (MINI / f"{file}.pddl").read_text()
    folder = _variant(tmp_path, **{file: text.replace(old, new)})
    with pytest.raises(CdpInputError) as info:
        load_domain(folder)
    err = info.value
    assert Path(err.path) == folder / f"{file}.pddl"  # type: ignore[arg-type]
    assert err.line == text[: text.index(old)].count("\n") + 1
    assert "unified-planning" in str(err)
    assert isinstance(err.__cause__, Exception)


def test_problem_without_init(tmp_path: Path) -> None:
    text = (MINI / "problem.pddl").read_text()
    start, end = text.index("  (:init"), text.index("  (:goal")
    folder = _variant(tmp_path, problem=text[:start] + text[end:])
    with pytest.raises(CdpInputError, match=r"no '\(:init \.\.\.\)' section"):
        load_domain(folder)


# issue 20: what the commands cannot run is refused where it is written


@pytest.mark.parametrize(
    ("case", "line", "col", "name"),
    [("no_agent", 25, 12, "wash"), ("zero_params", 25, 12, "tidy")],
)
def test_an_action_without_an_agent_is_refused_at_its_name(
    case: str, line: int, col: int, name: str
) -> None:
    with pytest.raises(CdpInputError) as info:
        load_domain(BAD / case)
    err = info.value
    assert (err.line, err.col) == (line, col)
    text = (BAD / case / "domain.pddl").read_text().splitlines()[line - 1]
    assert text[col - 1 :].startswith(name)  # the column is the action's name
    assert err.trail == (f"action {name}", "parameters")
    assert "add '?a - agent'" in str(err)


def test_plain_pddl_without_agents_still_reads() -> None:
    """pddlgym's domains have no agents: read_pddl reads them, only a domain folder
    (what the commands run) needs one agent parameter per action."""
    read_pddl(BAD / "no_agent" / "domain.pddl", BAD / "no_agent" / "problem.pddl")
    with pytest.raises(CdpInputError, match="exactly one agent"):
        read_pddl(BAD / "no_agent" / "domain.pddl", BAD / "no_agent" / "problem.pddl", agents=True)


def test_an_agent_type_that_is_not_declared_is_named_in_the_hint(tmp_path: Path) -> None:
    text = (MINI / "domain.pddl").read_text()
    text = text.replace("agent item - object", "robot item - object").replace("- agent", "- robot")
    problem = (MINI / "problem.pddl").read_text().replace("- agent", "- robot")
    with pytest.raises(CdpInputError) as info:
        load_domain(_variant(tmp_path, text, problem))
    assert "no parameter of type agent (?i - item ?a - robot)" in str(info.value)
    assert "declare the type agent" in str(info.value)


@pytest.mark.parametrize(
    "flag",
    [
        ":conditional-effects",
        ":numeric-fluents",
        ":fluents",
        ":adl",
        ":disjunctive-preconditions",
        ":existential-preconditions",
        ":universal-preconditions",
        ":quantified-preconditions",
        ":time",
        ":derived-predicates",
        ":durative-actions",
    ],
)
def test_every_requirement_the_grounding_cannot_honour_is_refused(
    tmp_path: Path, flag: str
) -> None:
    text = (MINI / "domain.pddl").read_text()
    old = ":negative-preconditions :equality)"
    new = f":negative-preconditions :equality\n    {flag.upper()})"
    with pytest.raises(UnsupportedError) as info:
        load_domain(_variant(tmp_path, domain=text.replace(old, new)))
    err = info.value
    assert (err.line, err.col) == (4, 5)
    assert str(err).endswith(
        f"unsupported requirement {flag}: the grounding honours only"
        " :strips :typing :negative-preconditions :equality :action-costs"
        + (" (unit action costs need only :action-costs)" if "fluents" in flag else "")
        + (
            " (declare the parts used: :strips :typing :negative-preconditions :equality)"
            if flag == ":adl"
            else ""
        )
    )


def test_every_supported_requirement_reads(tmp_path: Path) -> None:
    from cdp_symbolic.pddl.fragment import SUPPORTED_REQUIREMENTS

    text = (MINI / "domain.pddl").read_text()
    old = "(:requirements :strips :typing :negative-preconditions :equality)"
    model = load_domain(
        _variant(
            tmp_path,
            domain=text.replace(old, f"(:requirements {' '.join(SUPPORTED_REQUIREMENTS)})"),
        )
    )
    assert {a.name for a in model.problem.actions} == {"pick", "pour", "blend"}


@pytest.mark.parametrize(
    ("file", "old", "new"),
    [
        (
            "problem",
            "(on-counter bowl) (on-counter blender))",
            "(on-counter bowl;comment\n) (on-counter blender))",
        ),
        ("problem", "bowl - container)", "bowl;comment\n    - container)"),
        ("domain", "(hand-free ?a))\n", "(hand-free ?a));(or x\n"),
    ],
)
def test_a_comment_glued_to_a_name_reads_as_a_comment_in_both_readers(
    tmp_path: Path, file: str, old: str, new: str
) -> None:
    """``mug;comment``: our reader ends the name at ``;`` (PDDL comments start anywhere);
    unified-planning, handed the file as it is, took ``bowl;comment`` for a name. Both
    now read the same tokens: the model is the unchanged file's."""
    text = (MINI / f"{file}.pddl").read_text()
    assert text.count(old) == 1, old
    model = load_domain(_variant(tmp_path, **{file: text.replace(old, new)}))
    ref = load_domain(MINI)
    assert {o.name for o in model.problem.all_objects} == {o.name for o in ref.problem.all_objects}
    assert str(model.problem.initial_values) == str(ref.problem.initial_values)
    assert [str(a) for a in model.problem.actions] == [str(a) for a in ref.problem.actions]


def test_blank_comments_keeps_offsets() -> None:
    from cdp_symbolic.pddl.sexpr import blank_comments

    text = "(a b;c d\n ; e\n(f));g"
    out = blank_comments(text)
    assert out == "(a b    \n    \n(f))  "
    assert len(out) == len(text)
