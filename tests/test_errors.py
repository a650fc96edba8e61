"""Input errors keep their location through pickling (joblib workers) and render once."""

from __future__ import annotations

import pickle

from cdp_symbolic.errors import CdpInputError, UnsupportedError


def test_errors_survive_pickling() -> None:
    err = UnsupportedError(
        "conditional effect", path="d.pddl", line=3, col=4, hint="drop it", trail=("action pour",)
    )
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is UnsupportedError
    assert (back.path, back.line, back.col, back.hint) == ("d.pddl", 3, 4, "drop it")
    assert str(back) == str(err) == "d.pddl:3:4: error: action pour: conditional effect (drop it)"


def test_error_without_location() -> None:
    assert str(CdpInputError("bad")) == "<input>: error: bad"


# -- issue 20's messages: argv (and the files it names) -> exit 2 and one line ----------
#
# Each row builds its files in tmp_path and returns (argv, expected stderr line); "{t}"
# in the expected line is tmp_path. The CLI runs in this process: any exception other
# than an input error (a traceback) fails the row.

import re  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
FURNITURE = str(ROOT / "domains" / "furniture")
PAINTED = str(ROOT / "tests" / "data" / "good" / "painted")
_PROGRESS = re.compile(r"^cdp_symbolic\.progress: |^note: ")

ONE_GOAL = "goals:\n  - name: {name}\n    htn: {{chain: ['(fetch seat)']}}\n"
# a multi-line folded condition whose third atom is misspelt (line 6, column 12)
MULTILINE = (
    "goals:\n"
    "  - name: Seat\n"
    "    condition: >-\n"
    "      (and (attached front_legs seat)\n"
    "           (at-bench seat)\n"
    "           (attached back_legs seaat))\n"
    "    htn: {chain: ['(fetch seat)']}\n"
)
STUDY = "seed: 0\ntrials: 1\ndomains: [{d}]\n{rest}\n"


def _spec(t: Path, text: str | bytes) -> str:
    data = text if isinstance(text, bytes) else text.encode()
    (t / "s.yaml").write_bytes(data)
    return str(t / "s.yaml")


def _study(t: Path, rest: str, domains: str = FURNITURE) -> str:
    (t / "st.yaml").write_text(STUDY.format(d=domains, rest=rest))
    return str(t / "st.yaml")


Row = Callable[[Path], tuple[list[str], str]]
MESSAGES: dict[str, Row] = {
    # duplicates and empty lists, in every comma list
    "eval --goals twice": lambda t: (
        ["eval", FURNITURE, "--goals", "Chair,Stool,Chair", "--out", f"{t}/o"],
        "--goals: error: goal 'Chair' is named twice",
    ),
    "eval --goals empty": lambda t: (
        ["eval", FURNITURE, "--goals", "", "--out", f"{t}/o"],
        "--goals: error: expected one or more comma-separated goal names, found ''",
    ),
    "eval --goals empty entry": lambda t: (
        ["eval", FURNITURE, "--goals", "Chair,,Stool", "--out", f"{t}/o"],
        "--goals: error: expected a goal name at position 2 of 'Chair,,Stool', found nothing",
    ),
    "eval --methods empty": lambda t: (
        ["eval", FURNITURE, "--methods", "", "--out", f"{t}/o"],
        "--methods: error: expected one or more comma-separated method names, found ''",
    ),
    "eval --methods only commas": lambda t: (
        ["eval", FURNITURE, "--methods", " , ", "--out", f"{t}/o"],
        "--methods: error: expected one or more comma-separated method names, found ' , '",
    ),
    "eval --methods twice": lambda t: (
        ["eval", FURNITURE, "--methods", "cdp,passive,cdp", "--out", f"{t}/o"],
        "--methods: error: method 'cdp' is named twice",
    ),
    "eval --methods alias twice": lambda t: (
        ["eval", FURNITURE, "--methods", "igm,igm-best-leaf", "--out", f"{t}/o"],
        "--methods: error: method 'igm-best-leaf' is named twice (as 'igm': the same method)",
    ),
    "diagnose --goals twice": lambda t: (
        ["diagnose", FURNITURE, "--goals", "Stool,Chair,Stool"],
        "--goals: error: goal 'Stool' is named twice",
    ),
    "diagnose --goals empty": lambda t: (
        ["diagnose", FURNITURE, "--goals", ""],
        "--goals: error: expected one or more comma-separated goal names, found ''",
    ),
    "dataset --robots twice": lambda t: (
        ["dataset", FURNITURE, "--joint", "--robots", "cdp,cdp", "--out", f"{t}/d"],
        "--robots: error: method 'cdp' is named twice",
    ),
    "study goals twice": lambda t: (
        ["sweep", _study(t, "goals: [Chair, Chair]\ngrid: {method: [cdp]}"), "--out", f"{t}/w"],
        "{t}/st.yaml:4:16: error: goals: value 'Chair' is listed twice",
    ),
    "study goal empty": lambda t: (
        ["sweep", _study(t, "goals: [Chair, '']\ngrid: {method: [cdp]}"), "--out", f"{t}/w"],
        "{t}/st.yaml:4:16: error: goals: expected a goal name, found nothing",
    ),
    "study method alias twice": lambda t: (
        ["sweep", _study(t, "grid: {method: [igm, igm-best-leaf]}"), "--out", f"{t}/w"],
        "{t}/st.yaml:4:22: error: method 'igm-best-leaf' is listed twice"
        " (first as 'igm': the same method)",
    ),
    "study option key twice": lambda t: (
        [
            "sweep",
            _study(t, "grid: {method: [cdp], max-switches: [1], max_switches: [2]}"),
            "--out",
            f"{t}/w",
        ],
        "{t}/st.yaml:4:42: error: duplicate key 'max_switches' in a grid block",
    ),
    "study domain twice": lambda t: (
        [
            "sweep",
            _study(t, "grid: {method: [cdp]}", f"{FURNITURE}, {FURNITURE}/."),
            "--out",
            f"{t}/w",
        ],
        f"{{t}}/st.yaml:3:{13 + len(FURNITURE)}: error: domains: '{FURNITURE}/.' is listed"
        f" twice (first at {{t}}/st.yaml:3:11)",
    ),
    # goal names the spec loader refuses at the name's line
    "spec goal name empty": lambda t: (
        ["diagnose", PAINTED, "--specs", _spec(t, ONE_GOAL.format(name="''"))],
        "{t}/s.yaml:2:11: error: expected a goal name, found an empty one",
    ),
    "spec goal name trailing space": lambda t: (
        ["diagnose", PAINTED, "--specs", _spec(t, ONE_GOAL.format(name="'Seat '"))],
        "{t}/s.yaml:2:11: error: goal name 'Seat ' starts or ends with a space: expected 'Seat'",
    ),
    "spec goal name with a comma": lambda t: (
        ["diagnose", PAINTED, "--specs", _spec(t, ONE_GOAL.format(name="Seat, painted"))],
        "{t}/s.yaml:2:11: error: goal name 'Seat, painted' holds a comma: expected a name"
        " without one (--goals separates names with commas)",
    ),
    "spec goal name with a tab": lambda t: (
        ["diagnose", PAINTED, "--specs", _spec(t, ONE_GOAL.format(name='"Se\\tat"'))],
        "{t}/s.yaml:2:11: error: goal name 'Se\\tat' holds the control character U+0009",
    ),
    # a misspelt atom of a multi-line condition: the atom's own line and column
    "multi-line condition atom": lambda t: (
        ["diagnose", PAINTED, "--specs", _spec(t, MULTILINE)],
        "{t}/s.yaml:6:12: error: goal 'Seat': condition atom (attached back_legs seaat)"
        " can never be true (unknown or unreachable)"
        " (did you mean (attached back_legs seat)?)",
    ),
    "spec with a NUL byte": lambda t: (
        ["diagnose", PAINTED, "--specs", _spec(t, "goals:\n  - name: A\x00B\n")],
        "{t}/s.yaml:2:12: error: expected YAML text, found the control character U+0000",
    ),
    "spec not UTF-8": lambda t: (
        ["diagnose", PAINTED, "--specs", _spec(t, b"goals:\n  - name: \xe9t\n")],
        "{t}/s.yaml:2:11: error: expected UTF-8 text, found byte 0xe9 (save the file as UTF-8)",
    ),
}


@pytest.mark.parametrize("case", sorted(MESSAGES))
def test_issue_20_messages(case: str, tmp_path: Path, capsys) -> None:
    from cdp_symbolic.cli import _run

    argv, expected = MESSAGES[case](tmp_path)
    code = _run(argv, None)
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip() and not _PROGRESS.search(ln)]
    assert code == 2, err
    assert lines == [expected.replace("{t}", str(tmp_path))], err
    assert not any((tmp_path / n).exists() for n in ("o", "d", "w")), "nothing written"


def test_parse_names_keeps_order_and_checks_shape_without_names() -> None:
    from cdp_symbolic.commands.args import parse_names

    known = ["Chair", "Stool", "Table"]
    assert parse_names(" Stool , Chair", known, "--goals", "goal") == ["Stool", "Chair"]
    assert parse_names(None, known, "--goals", "goal", known) == known
    assert parse_names("Anything,Else", None, "--goals", "goal") == ["Anything", "Else"]
    for text, needle in [
        ("", "found ''"),
        ("Chair,", "position 2 of 'Chair,', found nothing"),
        ("A,B,A", "goal 'A' is named twice"),
    ]:
        with pytest.raises(CdpInputError, match=re.escape(needle)):
            parse_names(text, None, "--goals", "goal")
    with pytest.raises(CdpInputError, match=re.escape("'new' is named twice (as 'old'")):
        parse_names(
            "old,new",
            ["old", "new"],
            "-m",
            "method",
            canonical=lambda m: "new" if m == "old" else m,
        )


def test_suggest_ignores_case_and_keeps_the_defined_spelling() -> None:
    from cdp_symbolic.errors import suggest

    assert suggest("CDP", ["cdp", "passive"]) == "did you mean cdp?"
    assert suggest("plain oatmeal", ["Plain Oatmeal", "Fruit Oatmeal"]) == (
        "did you mean Plain Oatmeal?"
    )
    assert suggest("cdpp", ["cdp", "oracle"]) == "did you mean cdp?"
    assert suggest("nope", ["cdp", "oracle"]) is None
