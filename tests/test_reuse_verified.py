"""Every re-use is verified against the marker's sha256 (artifacts.verify_files):
compile's unchanged check and its fd_cache.json recompute on a mismatch, with one
warning line; datasets and models are inputs, so a mismatch refuses with exit 2.
"""

from __future__ import annotations

import json
from pathlib import Path

from cdp_symbolic.artifacts import MARKER, file_sha256
from cdp_symbolic.cli import _run

ROOT = Path(__file__).resolve().parent.parent
FURNITURE = str(ROOT / "domains" / "furniture")


def _cli(capsys, argv, only=None):
    code = _run(argv, only)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def _one_error_line(err: str) -> None:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "error" in lines[0] and "Traceback" not in err, err


def _rerecord(folder: Path, name: str) -> None:
    """Make the marker agree with an edited file (what a careless tool might do)."""
    marker = json.loads((folder / MARKER).read_text())
    marker["sha256"][name] = file_sha256(folder / name)
    (folder / MARKER).write_text(json.dumps(marker))


def _warnings(err: str) -> list[str]:
    return [ln for ln in err.splitlines() if ln.startswith("warning:")]


# --- compile -----------------------------------------------------------------------------


def test_compile_checks_its_artifacts_before_saying_unchanged(capsys, tmp_path):
    out = tmp_path / "b"
    argv = [FURNITURE, "--no-fd", "--out", str(out), "--json"]
    code, first, _ = _cli(capsys, argv, "compile")
    assert code == 0
    table = (out / "cdp_table.json").read_bytes()
    code, again, err = _cli(capsys, argv[:-1], "compile")
    assert code == 0 and "artifacts unchanged" in again and not _warnings(err)

    (out / "cdp_table.json").write_bytes(b"")  # truncate -s 0
    code, text, err = _cli(capsys, argv[:-1], "compile")
    assert code == 0 and "artifacts unchanged" not in text and "written to" in text
    (warning,) = _warnings(err)
    assert "cdp_table.json" in warning and "sha256" in warning
    assert (out / "cdp_table.json").read_bytes() == table

    manifest = json.loads((out / "manifest.json").read_text())
    manifest["mean_length"] = 99.0  # an edited manifest is not printed as the truth
    (out / "manifest.json").write_text(json.dumps(manifest))
    code, text, err = _cli(capsys, argv, "compile")
    assert code == 0 and json.loads(text)["mean_length"] == json.loads(first)["mean_length"]
    assert "manifest.json" in _warnings(err)[0]


def test_a_manifest_of_the_wrong_types_is_compiled_again(capsys, tmp_path):
    out = tmp_path / "b"
    argv = [FURNITURE, "--no-fd", "--out", str(out)]
    assert _cli(capsys, argv, "compile")[0] == 0
    good = json.loads((out / "manifest.json").read_text())
    for bad in ({"goals": 5}, {"mean_length": "long"}, {"cdp": {"top": [1]}}):
        (out / "manifest.json").write_text(json.dumps({**good, **bad}))
        _rerecord(out, "manifest.json")
        code, text, err = _cli(capsys, argv, "compile")
        assert code == 0 and "Traceback" not in err and "written to" in text, err
        (warning,) = _warnings(err)
        assert "wrong type" in warning


def test_a_poisoned_fd_cache_is_not_trusted(capsys, tmp_path):
    out = tmp_path / "b"
    assert _cli(capsys, [FURNITURE, "--out", str(out)], "compile")[0] == 0
    cache = json.loads((out / "fd_cache.json").read_text())
    (out / "fd_cache.json").write_text(json.dumps({k: [False, None] for k in cache}))
    # another seed: the compile runs, and reads the cache
    code, text, err = _cli(capsys, [FURNITURE, "--out", str(out), "--seed", "1"], "compile")
    assert code == 0, err
    assert "found no plan" not in err
    (warning,) = _warnings(err)
    assert "fd_cache.json" in warning and "Fast Downward runs again" in warning
    assert json.loads((out / "fd_cache.json").read_text()) == cache
