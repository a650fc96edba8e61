"""Output rule v2 (artifacts.py): a marked folder is replaced only by the command that
wrote it (or with --force), a single-file output never replaces another type of file
nor another command's listed file, the marker records a sha256 per file, and a
symbolic link is named as such.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cdp_symbolic.artifacts import (
    MARKER,
    ArtifactMismatch,
    OutputPolicy,
    OutputRefused,
    check_output,
    file_sha256,
    read_marker,
    require_verified,
    verify_files,
    write_dir_atomic,
    write_file_atomic,
)
from cdp_symbolic.cli import _run

ROOT = Path(__file__).resolve().parent.parent
FURNITURE = str(ROOT / "domains" / "furniture")
ROOM = str(ROOT / "domains" / "hide_and_seek" / "small-dense-room")
PNG = b"\x89PNG\r\n\x1a\n" + b"\0" * 16
GIF = b"GIF89a" + b"\0" * 16


def _cli(capsys, argv):
    code = _run(argv, None)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def _one_error_line(err: str) -> None:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "error" in lines[0] and "Traceback" not in err, err


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in folder.rglob("*")}


def _marked(folder: Path, command: str, files: dict[str, str | bytes]) -> None:
    write_dir_atomic(folder, files, OutputPolicy(command=command))


# --- a marked folder belongs to the command that wrote it --------------------------------


def test_diagnose_does_not_replace_a_dataset(capsys, tmp_path):
    out = tmp_path / "d"
    assert _cli(capsys, ["dataset", FURNITURE, "--per-goal", "10", "--out", str(out)])[0] == 0
    before = _snapshot(out)
    code, _, err = _cli(capsys, ["diagnose", FURNITURE, "--out", str(out)])
    assert code == 2 and _snapshot(out) == before
    _one_error_line(err)
    assert "cdp dataset" in err and "--force" in err
    # the same command replaces its own output; --force lets another one
    assert _cli(capsys, ["dataset", FURNITURE, "--per-goal", "10", "--out", str(out)])[0] == 0
    assert _cli(capsys, ["diagnose", FURNITURE, "--out", str(out), "--force"])[0] == 0
    assert read_marker(out)["command"] == "diagnose"


def test_compile_does_not_replace_a_model(capsys, tmp_path):
    sk = tmp_path / "models" / "sk"
    _marked(sk, "train", {"model.json": "{}\n", "weights.npz": b"weights"})
    before = _snapshot(sk)
    code, _, err = _cli(capsys, ["compile", FURNITURE, "--no-fd", "--out", str(sk)])
    assert code == 2 and _snapshot(sk) == before
    _one_error_line(err)
    assert "cdp train" in err


def test_the_library_rule_names_both_commands(tmp_path):
    _marked(tmp_path / "o", "eval", {"results.json": "{}\n"})
    with pytest.raises(OutputRefused, match="cdp eval.*cdp sweep"):
        check_output(tmp_path / "o", OutputPolicy(command="sweep"))
    check_output(tmp_path / "o", OutputPolicy(command="eval"))
    check_output(tmp_path / "o", OutputPolicy(command="sweep", force=True))


# --- single-file outputs -----------------------------------------------------------------


def test_a_plot_never_replaces_another_commands_results(capsys, tmp_path):
    out = tmp_path / "kitchen"
    _marked(out, "eval", {"results.json": '{"a": 1}\n'})
    before = _snapshot(out)
    for extra in ((), ("--force",)):
        argv = ["eval-predictor", FURNITURE, "--data", str(tmp_path / "ds")]
        argv += ["--model", str(tmp_path / "sk"), "--plot", str(out / "results.json"), *extra]
        code, _, err = _cli(capsys, argv)
        assert code == 2 and _snapshot(out) == before, err
        _one_error_line(err)
        assert "cdp eval" in err
    # the library writer refuses as well, whatever the bytes
    with pytest.raises(OutputRefused, match="cdp eval"):
        write_file_atomic(
            out / "results.json", PNG, OutputPolicy(command="eval-predictor", force=True)
        )
    assert _snapshot(out) == before


def test_a_gif_never_replaces_a_manifest(capsys, tmp_path):
    build = tmp_path / "build" / "kitchen"
    _marked(build, "compile", {"manifest.json": "{}\n", "cdp_table.json": "{}\n"})
    before = _snapshot(build)
    for extra in ((), ("--force",)):
        code, _, err = _cli(capsys, ["play", ROOM, "--gif", str(build / "manifest.json"), *extra])
        assert code == 2 and _snapshot(build) == before, err
        _one_error_line(err)
        assert "cdp compile" in err


def test_a_single_file_never_replaces_another_type(capsys, tmp_path):
    mine = tmp_path / "notes.gif"  # a text file, whatever its name says
    mine.write_text("my notes")
    code, _, err = _cli(capsys, ["play", ROOM, "--gif", str(mine), "--force"])
    assert code == 2 and mine.read_text() == "my notes"
    _one_error_line(err)
    assert "not a GIF" in err
    with pytest.raises(OutputRefused, match="not a GIF"):
        write_file_atomic(mine, GIF, OutputPolicy(force=True))
    png = tmp_path / "chart.png"
    png.write_bytes(PNG)
    with pytest.raises(OutputRefused, match="not a GIF"):
        write_file_atomic(png, GIF, OutputPolicy(force=True))
    with pytest.raises(OutputRefused, match="another type"):
        write_file_atomic(png, "text", OutputPolicy(force=True))
    assert png.read_bytes() == PNG and mine.read_text() == "my notes"
    # a file of the same type: with --force (as before)
    with pytest.raises(OutputRefused, match="--force"):
        write_file_atomic(png, PNG + b"new")
    write_file_atomic(png, PNG + b"new", OutputPolicy(force=True))
    assert png.read_bytes() == PNG + b"new"


def test_a_file_joins_a_marked_folder_with_its_sha256(tmp_path):
    out = tmp_path / "sk"
    _marked(out, "train", {"model.json": "{}\n"})
    policy = OutputPolicy(command="eval-predictor")
    write_file_atomic(out / "plot.png", PNG, policy)
    m = read_marker(out)
    assert m["added"] == {"plot.png": "eval-predictor"}
    assert m["sha256"]["plot.png"] == file_sha256(out / "plot.png")
    write_file_atomic(out / "plot.png", PNG + b"2", policy)  # its own file: redrawn
    assert read_marker(out)["sha256"]["plot.png"] == file_sha256(out / "plot.png")
    assert verify_files(out) is None
    with pytest.raises(OutputRefused, match="cdp eval-predictor"):  # not train's to replace
        write_file_atomic(out / "plot.png", PNG, OutputPolicy(command="play"))


# --- checksums ---------------------------------------------------------------------------


def test_the_marker_records_a_sha256_per_file(tmp_path):
    out = tmp_path / "o"
    write_dir_atomic(out, {"a.txt": "alpha", "sub/b.bin": b"\x00\x01"})
    m = json.loads((out / MARKER).read_text())
    assert sorted(m["sha256"]) == m["files"] == ["a.txt", "sub/b.bin"]
    assert m["sha256"]["a.txt"] == file_sha256(out / "a.txt")
    assert verify_files(out) is None and verify_files(out, ["a.txt"]) is None
    (out / "a.txt").write_text("alphA")
    bad = verify_files(out)
    assert bad is not None and bad[0] == out / "a.txt" and "sha256" in bad[1]
    assert verify_files(out, ["sub/b.bin"]) is None
    with pytest.raises(ArtifactMismatch, match="a.txt.*refusing"):
        require_verified(out, ["a.txt"], "rebuild it")
    (out / "sub" / "b.bin").unlink()
    assert "missing" in verify_files(out, ["sub/b.bin"])[1]
    assert "not among" in verify_files(out, ["c.txt"])[1]
    assert "no readable" in verify_files(tmp_path)[1]


# --- links -------------------------------------------------------------------------------


@pytest.mark.parametrize("target_kind", ["folder", "dangling"])
def test_a_symlinked_out_is_named_a_link(capsys, tmp_path, target_kind):
    target = tmp_path / "real"
    if target_kind == "folder":
        target.mkdir()
    link = tmp_path / "link"
    link.symlink_to(target)
    code, _, err = _cli(capsys, ["diagnose", FURNITURE, "--out", str(link)])
    assert code == 2 and link.is_symlink()
    _one_error_line(err)
    assert "symbolic link" in err and "not a folder" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == (
        ["link", "real"] if target_kind == "folder" else ["link"]
    )
