"""A failing compile's stderr: its first line is the error, and each error is said once
(issue 20's messages). Table-driven, through the CLI as a user runs it (stderr a pipe,
so progress would be plain lines); and the progress hold itself.
"""

from __future__ import annotations

import logging
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from cdp_symbolic.pddl.progress import PROGRESS_LOGGER, Held, heartbeat, hold

REPO = Path(__file__).resolve().parents[1]
DATA = Path(__file__).parent / "data"
LAB = DATA / "bad" / "dead_end" / "domains" / "lab"


def _kitchen_specs_plus(tmp_path: Path, name: str) -> Path:
    """The kitchen's 30 goals (progress lines for a pipe: one per tenth) and a bad one."""
    specs = tmp_path / "specs"
    shutil.copytree(REPO / "htn_specs" / "kitchen", specs)
    shutil.copy(DATA / "bad" / "htn" / name, specs / "zz_bad.yaml")
    return specs


def _mini_spec(tmp_path: Path) -> Path:
    """A spec for the mini kitchen: the compile then reaches the PDDL."""
    spec = tmp_path / "mini.yaml"
    spec.write_text('goals:\n  - name: Blend\n    htn:\n      chain: ["(blend blender)"]\n')
    return spec


def _glued_comment(tmp_path: Path) -> Path:
    dom = tmp_path / "domains" / "glued"
    shutil.copytree(REPO / "domains" / "furniture", dom)
    text = (dom / "problem.pddl").read_text()
    old = "(in-storage screwdriver) (in-storage allen_key))"
    assert text.count(old) == 1
    new = "(in-storage screwdriver;a comment\n) (in-storage allen_key))"
    (dom / "problem.pddl").write_text(text.replace(old, new))
    specs = tmp_path / "htn_specs" / "glued"
    shutil.copytree(REPO / "htn_specs" / "furniture", specs)
    return dom


# case -> (argv after "compile" given tmp_path, exit code, first stderr line's start
#          (relative to the repository or tmp_path), words of that line)
CASES = {
    "dead end (lab)": (
        lambda t: [str(LAB), "--no-fd"],
        2,
        lambda t: f"{LAB.parent.parent}/htn_specs/lab/bench.yaml:18:58: error: goal 'PCR Mix'",
        ("dead end: goal condition unreachable", "unmet (not (contains tube ethanol))"),
    ),
    "kitchen, a goal not executable after 30 good ones": (
        lambda t: [
            "domains/kitchen",
            "--specs",
            str(_kitchen_specs_plus(t, "not_executable.yaml")),
        ],
        2,
        lambda t: f"{t}/specs/zz_bad.yaml:5:11: error: goal 'Backwards'",
        ("step not applicable: (pour yogurt glass)",),
    ),
    "no agent parameter": (
        lambda t: [str(DATA / "bad" / "pddl" / "no_agent"), "--specs", str(_mini_spec(t))],
        2,
        lambda t: f"{DATA}/bad/pddl/no_agent/domain.pddl:25:12: error: action wash",
        ("exactly one agent parameter",),
    ),
    "zero parameters": (
        lambda t: [str(DATA / "bad" / "pddl" / "zero_params"), "--specs", str(_mini_spec(t))],
        2,
        lambda t: f"{DATA}/bad/pddl/zero_params/domain.pddl:25:12: error: action tidy",
        ("no parameters", "exactly one agent parameter"),
    ),
    "unsupported requirement": (
        lambda t: [
            str(DATA / "bad" / "pddl" / "unsupported_requirement"),
            "--specs",
            str(_mini_spec(t)),
        ],
        2,
        lambda t: f"{DATA}/bad/pddl/unsupported_requirement/domain.pddl:4:15: error: ",
        (":conditional-effects", ":strips :typing :negative-preconditions :equality :action-costs"),
    ),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_failing_compile_says_its_error_first_and_once(tmp_path: Path, case: str) -> None:
    argv, code, first, words = CASES[case]
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    out = subprocess.run(
        [sys.executable, "-m", "cdp_symbolic.cli", "compile", *argv(tmp_path)]
        + ["--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        cwd=REPO,
        env=env,
        timeout=600,
    )
    assert out.returncode == code, out.stderr
    lines = out.stderr.splitlines()
    assert lines and lines[0].startswith(first(tmp_path)), out.stderr
    for word in words:
        assert word in lines[0], (word, lines[0])
    assert len(lines) == 1, out.stderr  # no progress before or after, nothing twice
    assert "Traceback" not in out.stderr and not (tmp_path / "out").exists()


def test_a_name_glued_to_a_comment_compiles(tmp_path: Path) -> None:
    """``screwdriver;a comment``: unified-planning used to refuse it ("Found invalid
    expression"); both readers now read the name and skip the comment."""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    dom = _glued_comment(tmp_path)
    out = subprocess.run(
        [sys.executable, "-m", "cdp_symbolic.cli", "compile", str(dom)]
        + ["--out", str(tmp_path / "out"), "--json"],
        capture_output=True,
        text=True,
        cwd=REPO,
        env=env,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr
    assert '"fast_downward": "passed"' in out.stdout


# -- the hold ---------------------------------------------------------------------------


class _Records(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.INFO)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


@pytest.fixture()
def records():
    log = logging.getLogger(PROGRESS_LOGGER)
    handler, level = _Records(), log.level
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    yield handler
    log.removeHandler(handler)
    log.setLevel(level)


def test_held_progress_shows_on_release_the_latest_per_stage(records) -> None:
    seen: list[tuple[str, int, int]] = []
    with hold(lambda *a: seen.append(a)) as held:
        held("executability", 1, 3)
        held("executability", 2, 3)
        held("cdp table", 5, 9)
        logging.getLogger(PROGRESS_LOGGER).info("parsing %s ...", "p.pddl")
        assert seen == [] and records.messages == []
        held.release()
        assert seen == [("executability", 2, 3), ("cdp table", 5, 9)]
        assert records.messages == ["parsing p.pddl ..."]
        held("cdp table", 9, 9)  # after the release: as it comes
        logging.getLogger(PROGRESS_LOGGER).info("late")
    assert seen[-1] == ("cdp table", 9, 9) and records.messages[-1] == "late"
    assert held not in logging.getLogger(PROGRESS_LOGGER).filters


def test_an_error_drops_what_was_held_and_what_comes_later(records) -> None:
    seen: list[tuple[str, int, int]] = []
    with pytest.raises(ValueError), hold(lambda *a: seen.append(a)) as held:
        held("executability", 1, 3)
        with heartbeat("checking", after=0.0, every=60.0):
            pass
        raise ValueError("refused")
    held("cdp table", 1, 2)  # a worker's reader thread, before the worker stops
    logging.getLogger(PROGRESS_LOGGER).info("after")
    assert seen == [] and records.messages == ["after"]  # the filter is gone too
    assert held not in logging.getLogger(PROGRESS_LOGGER).filters


def test_a_block_that_ends_releases(records) -> None:
    seen: list[tuple[str, int, int]] = []
    with hold(lambda *a: seen.append(a)) as held:
        held("fast downward", 3, 3)
    assert seen == [("fast downward", 3, 3)]
    assert isinstance(held, Held)
    with hold(None) as quiet:  # no callback: records still held and released
        logging.getLogger(PROGRESS_LOGGER).info("x")
        quiet("stage", 1, 1)
    assert records.messages == ["x"]
