"""The sweep cache is verified before re-use (each entry's sha256, its rows' types),
a full disk or a file-size limit while storing a cell is one line with exit 2.
"""

from __future__ import annotations

import json
import os
import resource
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from cdp_symbolic.cli import _run
from cdp_symbolic.errors import CdpInputError

ROOT = Path(__file__).resolve().parent.parent
SMOKE = str(ROOT / "studies" / "smoke.yaml")


def _cache(out: Path) -> Path:
    return out.parent / f".{out.name}.sweep-cache"


def _cli(capsys, argv):
    code = _run(argv, None)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "o"
    assert _run(["sweep", SMOKE, "--out", str(out)], None) == 0
    return out


def _copy(smoke: Path, tmp_path: Path) -> Path:
    out = tmp_path / "o"
    shutil.copytree(smoke, out)
    shutil.copytree(_cache(smoke), _cache(out))
    return out


def _entries(out: Path) -> list[Path]:
    return sorted(p for p in _cache(out).glob("*.json"))


def _rerun(capsys, out: Path) -> tuple[int, str, str]:
    return _cli(capsys, ["sweep", SMOKE, "--out", str(out)])


def test_an_edited_row_is_recomputed(capsys, smoke, tmp_path):
    out = _copy(smoke, tmp_path)
    entry = _entries(out)[0]
    data = json.loads(entry.read_text())
    data["rows"][0]["extra_steps"] = 999
    entry.write_text(json.dumps(data))
    code, text, err = _rerun(capsys, out)
    assert code == 0 and "1 cells cached, 1 to run" in text, err
    (warning,) = [ln for ln in err.splitlines() if ln.startswith("warning:")]
    assert entry.name in warning and "sha256" in warning and "runs again" in warning
    assert (out / "runs.csv").read_bytes() == (smoke / "runs.csv").read_bytes()
    assert json.loads(entry.read_text())["rows"][0]["extra_steps"] != 999


@pytest.mark.parametrize(
    "edit",
    [
        lambda rows: rows[0].update(extra_steps="many"),
        lambda rows: rows[0].update(goal=["a", "list"]),
        lambda rows: rows.__setitem__(0, "a row"),
        lambda rows: rows[0].pop("pct_correct"),
    ],
    ids=["str-metric", "list-value", "str-row", "missing-column"],
)
def test_a_row_of_the_wrong_type_is_recomputed(capsys, smoke, tmp_path, edit):
    from cdp_symbolic.evaluation.sweep import _rows_digest

    out = _copy(smoke, tmp_path)
    entry = _entries(out)[1]
    data = json.loads(entry.read_text())
    edit(data["rows"])
    data["sha256"] = _rows_digest(data["rows"])  # the digest agrees: the types do not
    entry.write_text(json.dumps(data))
    code, text, err = _rerun(capsys, out)
    assert code == 0 and "Traceback" not in err and "1 to run" in text, err
    assert len([ln for ln in err.splitlines() if ln.startswith("warning:")]) == 1
    assert (out / "runs.csv").read_bytes() == (smoke / "runs.csv").read_bytes()


def test_a_full_disk_while_storing_a_cell_is_one_error(tmp_path):
    from cdp_symbolic.evaluation.sweep import _open_cache, _write_cached, plan_sweep
    from cdp_symbolic.evaluation.sweep_study import load_study

    out = tmp_path / "o"
    plan = plan_sweep(load_study(SMOKE), out)
    _open_cache(plan.cache_dir)
    key = plan.keys[0]
    tmp = plan.cache_dir / f".tmp-{os.getpid()}-{key}"
    tmp.symlink_to("/dev/full")  # every write there fails with ENOSPC
    with pytest.raises(CdpInputError, match="No space left on device") as info:
        _write_cached(plan.cache_dir, key, plan.jobs[0].cell, [{"x": 1}])
    assert f"{key}.json" in str(info.value)
    assert not tmp.exists() and not tmp.is_symlink()
    assert not (plan.cache_dir / f"{key}.json").exists()


def test_a_file_size_limit_during_a_sweep_is_one_line(tmp_path):
    out = tmp_path / "o"

    def limit() -> None:  # `ulimit -f 1`: a cache entry (about 2 kB) cannot be written
        resource.setrlimit(resource.RLIMIT_FSIZE, (1024, 1024))

    proc = subprocess.run(
        [sys.executable, "-m", "cdp_symbolic.cli", "sweep", SMOKE, "--out", str(out)],
        preexec_fn=limit,
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"},
    )
    assert proc.returncode == 2, proc.stderr
    lines = [  # a slow machine adds progress lines (the slow-parse heartbeat)
        ln
        for ln in proc.stderr.splitlines()
        if ln.strip() and not ln.startswith("cdp_symbolic.progress:")
    ]
    assert "Traceback" not in proc.stderr and len(lines) == 1, proc.stderr
    assert "sweep cache" in lines[0] and "too large" in lines[0].lower()
    assert not out.exists() and not list(_cache(out).glob(".tmp-*"))
