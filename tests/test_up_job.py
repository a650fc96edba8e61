"""The compile's unified-planning worker: its reading still vets every file, first.

The compile grounds from its own outlines and leaves unified-planning's parse to a
worker. A file that passes the outline checks but that unified-planning refuses must
still fail the compile with unified-planning's located error, ahead of any error of
a later stage, while a spec error (read before the PDDL) still comes first.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from cdp_symbolic.compiler.compile import Options, compile_domain
from cdp_symbolic.compiler.up_job import UpJob, UpRequest
from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.pddl import Source

# an equality between a board and an agent: our checks let it through, UP does not
UP_ONLY = "(and (at-bench ?b) (at-bench ?t) (not (= ?b ?a)) (not (tightened ?b ?t)))"


def _furniture(root: Path, tmp: Path, precondition: str | None = UP_ONLY) -> Path:
    dom = tmp / "domains" / "furniture"
    shutil.copytree(root / "domains" / "furniture", dom)
    shutil.copytree(root / "htn_specs" / "furniture", tmp / "htn_specs" / "furniture")
    if precondition is not None:
        text = (dom / "domain.pddl").read_text()
        old = "(and (at-bench ?b) (at-bench ?t) (not (tightened ?b ?t)))"
        assert old in text
        (dom / "domain.pddl").write_text(text.replace(old, precondition))
    return dom


@pytest.mark.parametrize("fd", [True, False])
def test_a_file_only_unified_planning_refuses_fails_the_compile(root, tmp_path, fd) -> None:
    dom = _furniture(root, tmp_path)
    with pytest.raises(CdpInputError, match="unified-planning could not read this file") as err:
        compile_domain(dom, tmp_path / "out", opts=Options(fd=fd))
    assert Path(err.value.path) == dom / "domain.pddl"
    assert not (tmp_path / "out").exists()


def test_unified_planning_error_comes_before_a_later_stage_error(root, tmp_path) -> None:
    dom = _furniture(root, tmp_path)
    spec = tmp_path / "htn_specs" / "furniture" / "seating.yaml"
    text = spec.read_text()
    assert '"(fetch seat)"' in text
    spec.write_text(text.replace('"(fetch seat)"', '"(fetch no-such-object)"', 1))  # static check
    with pytest.raises(CdpInputError, match="unified-planning could not read"):
        compile_domain(dom, tmp_path / "out", opts=Options(fd=False))
    # the same spec error alone is the static check's
    ok = _furniture(root, tmp_path / "b", precondition=None)
    spec_b = tmp_path / "b" / "htn_specs" / "furniture" / "seating.yaml"
    spec_b.write_text(spec.read_text())
    with pytest.raises(CdpInputError) as err:
        compile_domain(ok, tmp_path / "out", opts=Options(fd=False))
    assert "unified-planning" not in err.value.message
    assert "no-such-object" in str(err.value)


def test_a_spec_read_error_comes_before_unified_planning(root, tmp_path) -> None:
    dom = _furniture(root, tmp_path)
    (tmp_path / "htn_specs" / "furniture" / "seating.yaml").write_text("goals: [\n")
    with pytest.raises(CdpInputError) as err:
        compile_domain(dom, tmp_path / "out", opts=Options(fd=False))
    assert "unified-planning" not in err.value.message
    assert Path(err.value.path).name == "seating.yaml"


def test_cli_reports_it_in_one_line(root, tmp_path) -> None:
    dom = _furniture(root, tmp_path)
    exe = Path(sys.executable).parent / "cdp-compile"
    out = subprocess.run(
        [str(exe), str(dom), "--out", str(tmp_path / "out")], capture_output=True, text=True
    )
    assert out.returncode == 2
    errors = [ln for ln in out.stderr.splitlines() if "error:" in ln]  # beside progress lines
    assert len(errors) == 1 and "domain.pddl: error: unified-planning could not" in errors[0]
    assert "Traceback" not in out.stderr


def test_the_worker_parses_and_runs_fast_downward(root, furniture) -> None:
    conditions = {g.name: tuple(g.condition) for g in furniture.goals.goals}
    dom = root / "domains" / "furniture"
    for request, ran in ((conditions, True), (None, False)):
        job = UpJob()
        try:
            job.submit(
                UpRequest(
                    Source.read(dom / "domain.pddl"), Source.read(dom / "problem.pddl"), request, {}
                )
            )
            assert job.parse_error() is None
            results, cache = job.fd()
        finally:
            job.cancel()
        if ran:
            assert set(results) == set(conditions) and len(cache) == len(conditions)
            assert all(ok and isinstance(n, int) and n > 0 for ok, n in results.values())
        else:
            assert (results, cache) == ({}, {})


def test_nothing_submitted_means_no_verdict() -> None:
    job = UpJob()
    assert job.parse_error() is None
    job.cancel()


def test_a_crashed_worker_does_not_hide_the_users_own_error(root, tmp_path, monkeypatch) -> None:
    """unified-planning that cannot even import (here: a stand-in that raises) stops the
    worker; the compile still reports the spec's own error, not the worker's death."""
    fake = tmp_path / "fake"
    (fake / "unified_planning").mkdir(parents=True)
    (fake / "unified_planning" / "__init__.py").write_text("raise MemoryError('no UP')\n")
    monkeypatch.setenv("PYTHONPATH", str(fake))
    dom = _furniture(root, tmp_path, precondition=None)
    spec = tmp_path / "htn_specs" / "furniture" / "seating.yaml"
    spec.write_text(spec.read_text().replace('"(fetch seat)"', '"(fetch no-such-object)"', 1))
    with pytest.raises(CdpInputError) as err:
        compile_domain(dom, tmp_path / "out", opts=Options(fd=False))
    assert "no-such-object" in err.value.message and "worker" not in err.value.message
