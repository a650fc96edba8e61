"""`cdp sweep`: same bytes on every backend and worker count, resume, bad study files."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

from cdp_symbolic.cli import _run

ROOT = Path(__file__).resolve().parent.parent
SMOKE = ROOT / "studies" / "smoke.yaml"


def _sweep(capsys, study: Path, out: Path, *extra: str) -> tuple[int, str, str]:
    code = _run(["sweep", str(study), "--out", str(out), *extra], None)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory) -> Path:
    """The smoke study once, on joblib with one worker: the reference bytes."""
    out = tmp_path_factory.mktemp("sweep") / "smoke"
    assert _run(["sweep", str(SMOKE), "--out", str(out)], None) == 0
    return out


def test_smoke_table_shape(smoke_run) -> None:
    lines = (smoke_run / "runs.csv").read_text().splitlines()
    head = lines[0].split(",")
    assert head[:3] == ["domain", "method", "informativeness"]
    assert {"g_scale", "ties", "width", "epsilon", "goal", "trial", "extra_steps"} <= set(head)
    assert len(lines) == 1 + 2 * 3  # 2 cells x 3 furniture goals x 1 trial
    ties = head.index("ties")
    assert [ln.split(",")[ties] for ln in lines[1:]] == ["order"] * 3 + ["random"] * 3
    summary = (smoke_run / "summary.md").read_text()
    assert "mean ± sd" in summary and "| 1 | order | 3 |" in summary and "ties decided" in summary
    assert (smoke_run / "furniture-methods.png").read_bytes()[:4] == b"\x89PNG"
    pq = pytest.importorskip("pyarrow.parquet")
    table = pq.read_table(smoke_run / "runs.parquet")
    assert table.num_rows == 6 and table.column_names == head


def test_same_bytes_with_two_joblib_workers(capsys, smoke_run, tmp_path) -> None:
    code, _, _ = _sweep(capsys, SMOKE, tmp_path / "w2", "--workers", "2")
    assert code == 0
    assert (tmp_path / "w2" / "runs.csv").read_bytes() == (smoke_run / "runs.csv").read_bytes()


@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="ray is not installed")
def test_same_bytes_on_ray(capsys, smoke_run, tmp_path) -> None:
    code, out, err = _sweep(capsys, SMOKE, tmp_path / "ray", "--backend", "ray", "--workers", "2")
    assert code == 0, err
    assert "to run on ray" in out
    assert (tmp_path / "ray" / "runs.csv").read_bytes() == (smoke_run / "runs.csv").read_bytes()


def _cache(out: Path) -> Path:
    return out.parent / f".{out.name}.sweep-cache"


def test_resume_recomputes_only_the_missing_cell(capsys, tmp_path) -> None:
    out = tmp_path / "r"
    assert _sweep(capsys, SMOKE, out)[0] == 0
    first = (out / "runs.csv").read_bytes()
    entries = sorted(_cache(out).glob("*.json"))
    assert len(entries) == 2
    entries[0].unlink()
    kept = entries[1].stat().st_mtime_ns
    code, text, _ = _sweep(capsys, SMOKE, out)
    assert code == 0 and "1 cells cached, 1 to run" in text and "reused 1" in text
    assert entries[1].stat().st_mtime_ns == kept  # the finished cell was not rewritten
    assert (out / "runs.csv").read_bytes() == first
    code, text, _ = _sweep(capsys, SMOKE, out)  # all finished: nothing runs
    assert code == 0 and "ran 0 cells, reused 2" in text


def test_interrupted_sweep_keeps_finished_cells(smoke_run, tmp_path) -> None:
    from cdp_symbolic.evaluation.sweep import plan_sweep, run_sweep
    from cdp_symbolic.evaluation.sweep_study import load_study

    out = tmp_path / "i"
    plan = plan_sweep(load_study(SMOKE), out)

    def ctrl_c(done: int, total: int) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(plan, progress=ctrl_c)  # interrupted right after the first cell
    assert len(list(_cache(out).glob("*.json"))) == 1 and not out.exists()
    plan = plan_sweep(load_study(SMOKE), out)
    assert len(plan.cached) == 1 and len(plan.todo) == 1
    res = run_sweep(plan)
    assert (res.computed, res.reused) == (1, 1)
    assert res.files["runs.csv"] == (smoke_run / "runs.csv").read_text()


def test_cache_folder_not_ours_is_refused(capsys, tmp_path) -> None:
    out = tmp_path / "x"
    _cache(out).mkdir()
    (_cache(out) / "mine.txt").write_text("user data")
    code, _, err = _sweep(capsys, SMOKE, out)
    assert code == 2 and "not made by cdp sweep" in err
    assert (_cache(out) / "mine.txt").read_text() == "user data"


FURNITURE = ROOT / "domains" / "furniture"
BAD = {  # study text ({D}: the furniture domain), where the error points, what it says
    "unknown_key": (
        "seed: 0\ntrials: 1\ndomains: [{D}]\ngrid: {method: cdp}\ntrails: 3\n",
        ":5:1:",
        "did you mean trials?",
    ),
    "unknown_factor": (
        "seed: 0\ntrials: 1\ndomains: [x]\ngrid:\n  method: cdp\n  g-scal: [goals]\n",
        ":6:3:",
        "did you mean g_scale?",
    ),
    "unknown_method": (
        "seed: 0\ntrials: 1\ndomains: [x]\ngrid:\n  method: [cdp, passiv]\n",
        ":5:17:",
        "did you mean passive?",
    ),
    "bad_value": (
        "seed: 0\ntrials: 1\ndomains: [x]\ngrid:\n  method: cdp\n  ties: [order, randm]\n",
        ":6:17:",
        "did you mean random?",
    ),
    "bad_epsilon": (
        "seed: 0\ntrials: 1\ndomains: [x]\ngrid:\n  method: cdp\n  epsilon: [0, 2]\n",
        ":6:16:",
        "epsilon must lie in [0, 1]",
    ),
    "bad_trials": (
        "seed: 0\ntrials: 0\ndomains: [x]\ngrid: {method: cdp}\n",
        ":2:9:",
        "integer >= 1",
    ),
    "syntax": ("seed: 0\ngrid: [method: cdp\n", ":3:1:", "YAML syntax error"),
    "exclude_nothing": (
        "seed: 0\ntrials: 1\ndomains: [x]\ngrid: {method: [cdp, passive]}\n"
        "exclude:\n  - {method: oracle}\n",
        ":6:5:",
        "matches no cell",
    ),
    "unknown_goal": (
        "seed: 0\ntrials: 1\ndomains:\n  - path: {D}\n    goals: [Chiar]\ngrid: {method: cdp}\n",
        ":5:13:",
        "did you mean Chair?",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_study_file_is_one_located_line(capsys, tmp_path, case) -> None:
    text, where, needle = BAD[case]
    study = tmp_path / "study.yaml"
    study.write_text(text.replace("{D}", str(FURNITURE)))
    code, _, err = _sweep(capsys, study, tmp_path / "out")
    assert code == 2
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert f"{study}{where} error:" in err and needle in err, err
    assert not (tmp_path / "out").exists()


def test_absurd_grid_is_refused_before_running(capsys, tmp_path) -> None:
    code, _, err = _sweep(capsys, SMOKE, tmp_path / "o", "--max-episodes", "5")
    assert code == 2 and "more than the limit of 5" in err
    assert not _cache(tmp_path / "o").exists()


def test_import_does_not_load_ray() -> None:
    code = (
        "import sys, cdp_symbolic, cdp_symbolic.cli, cdp_symbolic.commands.sweep, "
        "cdp_symbolic.evaluation.sweep, cdp_symbolic.evaluation.sweep_backends, "
        "cdp_symbolic.evaluation.sweep_output; print('ray' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.split()
    assert out == ["False"]


def test_out_inside_an_input_is_refused_before_running(capsys) -> None:
    out = FURNITURE / "sweep-out"
    code, _, err = _sweep(capsys, SMOKE, out)
    assert code == 2 and "input" in err and err.count("\n") == 1
    assert not out.exists() and not _cache(out).exists()


def test_study_report_pairs_episodes_and_shows_every_configuration(tmp_path) -> None:
    spec = importlib.util.spec_from_file_location(
        "study_report", ROOT / "tools" / "study_report.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    (tmp_path / "s").mkdir()
    lines = ["domain,method,ties,goal,trial,extra_steps,pct_correct"]
    # per tie rule: ours' and theirs' extra steps on goals g0..g9 (the same draws per pair)
    plan = {
        "order": ([0, 1] * 5, [2, 3] * 5),  # ours ahead
        "random": ([3, 4] * 5, [1, 1, 1, 2, 1] * 2),  # ours behind
        "cand": ([1, 2] * 5, [1, 2] * 5),
    }  # level
    for ties, (mine, theirs) in plan.items():
        for method, vals in (("cdp", mine), ("igm", theirs)):
            lines += [f"kitchen,{method},{ties},g{g},0,{v},50.0" for g, v in enumerate(vals)]
    (tmp_path / "s" / "runs.csv").write_text("\n".join(lines) + "\n")
    page = mod.report(tmp_path / "s", "cdp", 0, 500)
    assert "| kitchen | igm | 1 / 1 / 1 |" in page
    # 10 goals: exact sign-flip p = 2 / 2^10; Holm over the page's 8 cells (3 ties x 2
    # metrics, 2 option rows), four of them at p = 2 / 2^10: 8 x 2 / 1024 = 0.0156
    assert "| order | 10 | 10 | −2.00 [−2.00, −2.00] ahead (p_holm 0.0156, d_z n/a) |" in page
    assert "| random | 10 | 10 | +2.30 [" in page and "behind (p_holm 0.0156, d_z +3.41)" in page
    assert "| cand | 10 | 10 | +0.00 [+0.00, +0.00] level (p_holm 1, d_z +0.00) |" in page
    assert page == mod.report(tmp_path / "s", "cdp", 0, 500)  # seeded: the same bytes


def test_study_report_options_use_one_configuration_each(tmp_path) -> None:
    """The options table pairs each level with the default at the other options'
    defaults only: a default episode is not reused across other options' levels."""
    spec = importlib.util.spec_from_file_location(
        "study_report", ROOT / "tools" / "study_report.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    (tmp_path / "s").mkdir()
    d = mod._defaults()
    ties_other = next(v for v in ("random", "order", "cand") if v != d["ties"])
    width_other = "full" if d["width"] != "full" else "1"
    lines = ["domain,method,ties,width,goal,trial,extra_steps,pct_correct"]
    for ties in (d["ties"], ties_other):
        for width in (d["width"], width_other):
            for g in range(4):
                v = 1 + (ties != d["ties"]) + 10 * (width != d["width"])
                lines.append(f"kitchen,cdp,{ties},{width},g{g},0,{v},50.0")
                lines.append(f"kitchen,igm,{ties},{width},g{g},0,{v},50.0")
    (tmp_path / "s" / "runs.csv").write_text("\n".join(lines) + "\n")
    page = mod.report(tmp_path / "s", "cdp", 0, 200)
    row = next(r for r in page.splitlines() if r.startswith(f"| kitchen | ties | {ties_other}"))
    # 4 pairs (one configuration), not 8 (pooled over both widths); +1 step each
    assert "| 4 | 4 | +1.00 [+1.00, +1.00] level |" in row


def test_blocks_exclude_and_old_method_names(tmp_path) -> None:
    from cdp_symbolic.baselines.registry import ALIASES
    from cdp_symbolic.evaluation.sweep_study import load_study

    old, new = next(iter(ALIASES.items()))
    study = tmp_path / "s.yaml"
    study.write_text(
        f"seed: 0\ntrials: 1\ndomains: [x]\ngrid:\n"
        f"  - {{method: cdp, ties: [order, random]}}\n"
        f"  - {{method: [{old}, cdp]}}\n"
        f"exclude:\n  - {{method: cdp, ties: random}}\n"
    )
    s = load_study(study)
    assert [(m, o.ties.value) for m, o in s.configs] == [("cdp", "order"), (new, "order")]
    assert s.notices == (f"{study}:6:15: note: method {old!r} is now called {new!r}",)


def test_a_billion_laughs_study_is_refused_at_once(tmp_path, capsys):
    from cdp_symbolic.cli import _run

    rows = ["a: &a [x, x, x, x, x, x, x, x, x, x]"]
    for prev, name in zip("abcdef", "bcdefg", strict=True):
        rows.append(f"{name}: &{name} [" + ", ".join([f"*{prev}"] * 10) + "]")
    study = tmp_path / "bomb.yaml"
    study.write_text("\n".join(rows) + "\n")
    assert _run(["sweep", str(study), "--out", str(tmp_path / "o")], None) == 2
    err = capsys.readouterr().err
    assert "expands the file past" in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()
