"""``cdp belief``'s history inputs: ``--history``, ``--history-file``, ``--batch``;
every mistake at its own ``path:line:col`` (one line, exit 2, no traceback)."""

from __future__ import annotations

import io
import json
import os
import sys
from pathlib import Path

import pytest

from cdp_symbolic.cli import _run
from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.inference import history as hist
from cdp_symbolic.inference.history import Turn, parse_history, parse_turns

H2 = "human:(gather oats), robot:(gather yogurt)"


def _cli(capsys, argv: list[str]) -> tuple[int, str, str]:
    code = _run(argv, None)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def _belief(root: Path, *argv: str) -> list[str]:
    return ["belief", str(root / "domains" / "kitchen"), *argv]


def _stdin(monkeypatch, data: bytes) -> None:
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(data)))


# -- the parser --------------------------------------------------------------------------


def test_turns_and_their_places() -> None:
    text = "  Human : ( Gather  Oats ) ,\n\n robot:(gather\tyogurt),"
    got = parse_turns(text, "f.txt", line=4)
    assert [t.turn for t in got] == [
        Turn("human", "(gather oats)"),
        Turn("robot", "(gather yogurt)"),
    ]
    assert [(t.path, t.line, t.col) for t in got] == [("f.txt", 4, 3), ("f.txt", 6, 2)]
    assert parse_history(H2) == [Turn("human", "(gather oats)"), Turn("robot", "(gather yogurt)")]
    assert parse_history("") == parse_history(" \n\t ") == []


# (history, where, what): the error line is "--history:WHERE: error: WHAT..."
MISTAKES = [
    (
        "human:(gather oats) robot:(gather yogurt)",
        "1:21",
        "expected ',' between turns (or the end of the history), found 'robot:(gather yogurt)'",
    ),
    (
        "human:(gather oats),\n  robot (gather yogurt)",
        "2:9",
        "expected ':' after the agent name 'robot', found '(gather yogurt)'",
    ),
    ("human:(gather oats", "1:7", "expected ')' closing the step opened here, found the end"),
    ("human:()", "1:7", "expected a step like (gather oats), found '()'"),
    ("human:(a (b))", "1:10", "expected ')' closing the step, found '(' (steps do not nest)"),
    (", human:(gather oats)", "1:1", "expected a turn 'agent:(step ...)' (an agent name"),
    ("human:(gather oats),,", "1:21", "expected a turn 'agent:(step ...)'"),
    ("human:gather oats", "1:7", "expected '(' opening a step such as (gather oats), found 'gat"),
    ("human gather oats", "1:7", "expected ':' after the agent name 'human', found 'gather oats'"),
    ("7:(gather oats)", "1:1", "expected a turn 'agent:(step ...)'"),
    ("human:(gather oats)\n\n\n   x", "4:4", "expected ',' between turns"),
]


@pytest.mark.parametrize(("history", "where", "what"), MISTAKES)
def test_a_mistake_is_reported_where_it_is(history: str, where: str, what: str) -> None:
    with pytest.raises(CdpInputError) as exc:
        parse_turns(history)
    assert exc.value.render().startswith(f"--history:{where}: error: {what}")


def test_parsing_is_linear_in_the_history() -> None:
    """100,000 turns over as many lines: each turn's line is counted once (a quadratic
    line count would take minutes)."""
    text = ",\n".join(["robot:(move a b)"] * 100_000) + ",\nrobot:(move a b"
    with pytest.raises(CdpInputError) as exc:
        parse_turns(text, "big")
    assert exc.value.render().startswith("big:100001:7: error: expected ')'")


# -- --history ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("history", "line"),
    [
        (
            "human:(gather oats), robot:(pour oats glass)",
            "--history:1:22: error: history step 2 (robot:(pour oats glass)): not applicable",
        ),
        (
            "human:(gather oats),\n human:(gather oats)",
            "--history:2:2: error: history step 2 (human:(gather oats)): the step was already",
        ),
        ("human:(fly away)", "--history:1:1: error: history step 1 (human:(fly away)): no such"),
        (
            "human:(gather oats) robot:(gather yogurt)",
            "--history:1:21: error: expected ',' between turns",
        ),
    ],
)
def test_bad_history_one_line_at_its_place(capsys, root, history: str, line: str) -> None:
    code, out, err = _cli(capsys, _belief(root, "--history", history))
    assert code == 2 and out == "" and err.startswith(line), err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


# -- --history-file ----------------------------------------------------------------------


def test_history_file_past_the_command_line_limit(capsys, root, tmp_path: Path) -> None:
    """A history file over 128 kB (the size at which argv gives E2BIG): the same answer
    as ``--history``; a history may span lines."""
    path = tmp_path / "h.txt"
    path.write_text(H2.replace(", ", ",\n" + " " * 200_000 + "\n"), encoding="utf-8")
    assert path.stat().st_size > 200_000
    code, from_file, err = _cli(capsys, _belief(root, "--history-file", str(path), "--json"))
    assert code == 0, err
    assert from_file == _cli(capsys, _belief(root, "--history", H2, "--json"))[1]


def test_history_file_mistake_at_its_line(capsys, root, tmp_path: Path) -> None:
    path = tmp_path / "h.txt"
    path.write_text("human:(gather oats),\nrobot:(gather yogurt)\nhuman:(gather salt)\n")
    code, _, err = _cli(capsys, _belief(root, "--history-file", str(path)))
    assert code == 2 and err == f"{path}:3:1: error: expected ',' between turns (or the end of" + (
        " the history), found 'human:(gather salt)'\n"
    )
    path.write_text("human:(gather oats),\n\nrobot:(pour oats glass)\n")
    code, _, err = _cli(capsys, _belief(root, "--history-file", str(path)))
    assert code == 2 and err.startswith(f"{path}:3:1: error: history step 2")


def _file(data: bytes):
    def make(tmp_path: Path) -> Path:
        (tmp_path / "b.txt").write_bytes(data)
        return tmp_path / "b.txt"

    return make


def _fifo(tmp_path: Path) -> Path:
    p = tmp_path / "fifo"
    os.mkfifo(p)
    return p


@pytest.mark.parametrize(
    ("make", "needle"),
    [
        (lambda t: Path("/dev/zero"), "expected a regular file holding a history, found a special"),
        (_fifo, "expected a regular file holding a history, found a special file"),
        (lambda t: t, "expected a regular file holding a history, found a folder"),
        (lambda t: t / "missing.txt", "cannot read the history file: No such file"),
        (_file(b"human:(\xff)"), "b.txt:1:8: error: not valid UTF-8: byte 0xff"),
        (_file(b" " * 101), "b.txt: error: history file too large: over the 100-byte limit"),
    ],
)
def test_history_file_bounded_reading(capsys, root, tmp_path, monkeypatch, make, needle) -> None:
    monkeypatch.setattr(hist, "MAX_HISTORY_BYTES", 100)
    path = make(tmp_path)
    code, out, err = _cli(capsys, _belief(root, "--history-file", str(path)))
    assert code == 2 and out == "" and needle in err and len(err.strip().splitlines()) == 1, err


def test_history_file_at_the_limit_is_read(capsys, root, tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(hist, "MAX_HISTORY_BYTES", 100)
    path = _file(b"human:(gather oats)" + b" " * 81)(tmp_path)
    code, out, err = _cli(capsys, _belief(root, "--history-file", str(path), "--json"))
    assert code == 0 and json.loads(out)["history"] == ["human:(gather oats)"], err


def test_history_sources_are_exclusive(capsys, root, tmp_path: Path) -> None:
    with pytest.raises(SystemExit) as exc:
        _run(_belief(root, "--history", H2, "--batch"), None)
    assert exc.value.code == 2 and "not allowed with" in capsys.readouterr().err


# -- --batch -----------------------------------------------------------------------------


def test_batch_one_json_line_per_history(capsys, root, monkeypatch) -> None:
    histories = [H2, "", "human:(gather oats) robot:(gather glass)", "human:(gather salt)"]
    data = "\n".join(histories[:3]).encode() + b"\r\n" + histories[3].encode()  # no final \n
    _stdin(monkeypatch, data)
    code, out, err = _cli(capsys, _belief(root, "--batch"))
    lines = out.splitlines()
    assert code == 2 and len(lines) == 4  # one line failed: exit 2 once stdin ended
    for k in (0, 1, 3):
        single = _cli(capsys, _belief(root, "--history", histories[k], "--json"))[1]
        assert json.loads(lines[k]) == json.loads(single)
    bad = "<stdin>:3:21: error: expected ',' between turns (or the end of the history), found"
    assert json.loads(lines[2])["line"] == 3 and json.loads(lines[2])["error"].startswith(bad)
    assert err.startswith(bad) and len(err.strip().splitlines()) == 1


def test_batch_illegal_step_and_long_line(capsys, root, monkeypatch) -> None:
    monkeypatch.setattr(hist, "MAX_HISTORY_BYTES", 60)
    data = b"human:(gather oats), robot:(pour oats glass)\n" + b"x" * 500 + b"\n" + H2.encode()
    _stdin(monkeypatch, data)
    code, out, err = _cli(capsys, _belief(root, "--batch"))
    rows = [json.loads(x) for x in out.splitlines()]
    assert code == 2 and len(rows) == 3
    assert rows[0]["error"].startswith("<stdin>:1:22: error: history step 2 (robot:(pour oats")
    assert rows[1] == {
        "line": 2,
        "error": "<stdin>:2: error: line too long: over the 60-byte" + (" limit of a history"),
    }
    assert rows[2]["history"] == ["human:(gather oats)", "robot:(gather yogurt)"]


def test_batch_all_good_exits_0(capsys, root, monkeypatch) -> None:
    _stdin(monkeypatch, (H2 + "\n").encode() * 3)
    code, out, err = _cli(capsys, _belief(root, "--batch", "--hazard", "0.1"))
    rows = [json.loads(x) for x in out.splitlines()]
    assert code == 0 and err == "" and len(rows) == 3 and rows[0] == rows[2]
    assert rows[0]["hazard"] == 0.1


def test_batch_answers_each_line_as_it_comes(root, tmp_path: Path) -> None:
    """A program holds the pipe open: the answer to a line comes before the next line
    is written."""
    import subprocess

    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parent.parent)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "cdp_symbolic.cli", *_belief(root, "--batch")],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
    )
    try:
        assert proc.stdin is not None and proc.stdout is not None
        for history in (H2, "human:(gather oats)"):
            proc.stdin.write(history.encode() + b"\n")
            proc.stdin.flush()
            row = json.loads(proc.stdout.readline())
            assert row["history"] == [str(t) for t in parse_history(history)]
        proc.stdin.close()
        assert proc.wait(timeout=120) == 0
    finally:
        proc.kill()
        proc.wait()


def test_batch_reader_going_away_is_no_traceback(root) -> None:
    """``cdp belief --batch ... | head -1``: the closed pipe stops the batch quietly."""
    import subprocess

    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parent.parent)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "cdp_symbolic.cli", *_belief(root, "--batch")],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
    )
    assert proc.stdin is not None and proc.stdout is not None and proc.stderr is not None
    proc.stdin.write(b"human:(gather oats)\n")
    proc.stdin.flush()
    assert json.loads(proc.stdout.readline())["history"] == ["human:(gather oats)"]
    proc.stdout.close()
    try:
        proc.stdin.write(b"human:(gather oats)\n" * 1000)
        proc.stdin.close()
    except BrokenPipeError:
        pass
    assert proc.wait(timeout=120) == 1
    assert "Traceback" not in proc.stderr.read().decode()


@pytest.mark.parametrize(
    "argv",
    [
        ["belief", "--batch", "--hazard", "0.1"],
        ["eval", "--out", "o", "--trials", "2"],
        ["compile", "--no-fd"],
        ["play", "--goal", "Plain Parfait"],
    ],
)
def test_the_parser_built_for_one_command_reads_it_alike(root, argv: list[str]) -> None:
    """cli builds only the options of the command being run: the same namespace."""
    from cdp_symbolic.cli import build_parser

    command = argv[0]
    argv = [command, str(root / "domains" / "kitchen"), *argv[1:]]
    full, one = build_parser().parse_args(argv), build_parser(None, command).parse_args(argv)
    assert vars(full) == vars(one)
