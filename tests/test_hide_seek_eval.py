"""Hide-and-seek compile artifacts, experiments, and the ``cdp eval`` / ``cdp play`` commands."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from cdp_symbolic.cli import main
from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.scenarios.hide_seek import experiment as ex
from cdp_symbolic.scenarios.hide_seek.compile import FILES, compile_map
from cdp_symbolic.scenarios.hide_seek.game import Scenario, load_scenario

ROOT = Path(__file__).resolve().parent.parent
SMALL = ROOT / "domains/hide_and_seek/small-dense-room"
SPEC = ROOT / "htn_specs/hide_and_seek/small-dense-room.yaml"


@pytest.fixture(scope="module")
def small() -> Scenario:
    return load_scenario(SMALL)


def cli(*argv: str) -> int:
    with pytest.raises(SystemExit) as done:
        main(list(argv))
    return int(done.value.code)


# --- compile ---------------------------------------------------------------------------


def test_compile_map_writes_three_deterministic_artifacts(tmp_path: Path) -> None:
    from cdp_symbolic.artifacts import MARKER, OutputPolicy, OutputRefused, output_policy

    a, b = tmp_path / "a", tmp_path / "b"
    (a).mkdir()
    (a / "stale.txt").write_text("a user's file")
    with pytest.raises(OutputRefused, match="not written by cdp_symbolic"):
        compile_map(SMALL, a, seed=3)  # an unmarked folder is never replaced
    assert (a / "stale.txt").read_text() == "a user's file"
    (a / "stale.txt").unlink()
    compile_map(SMALL, a, seed=3)
    (a / "stale.txt").write_text("from an older run")  # a marked folder: only with force
    with pytest.raises(OutputRefused, match="stale.txt"):
        compile_map(SMALL, a, seed=3)
    with output_policy(OutputPolicy(force=True)):
        m1 = compile_map(SMALL, a, seed=3)
    m2 = compile_map(SMALL, b, seed=3)
    assert sorted(p.name for p in a.iterdir()) == sorted((*FILES, MARKER))  # replaced whole
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "b"]  # no temp dirs left
    for name in ("cdp_map.json", "cdp_heatmap.png"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    strip = [{k: v for k, v in m.items() if k != "timings"} for m in (m1, m2)]
    assert strip[0] == strip[1]
    on_disk = json.loads((a / "manifest.json").read_text())
    assert {k: v for k, v in on_disk.items() if k != "timings"} == strip[0]
    assert (a / "cdp_heatmap.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    cdp = m1["cdp"]
    assert cdp["divergence"] == "disjoint" and cdp["theta"] == 12 and cdp["theta"] >= 4
    assert cdp["num_cdps"] == len(cdp["cells"]) == 9 and "spec" in cdp["theta_chosen_by"]
    assert cdp["theta_by_rule"] == cdp["theta"] and cdp["cdps_at_theta_4"] == 44
    assert m1["grounding"]["move_actions"] == {"hider": 170, "seeker": 170}
    assert len(m1["strategies"]) == 7 and len(m1["input_hash"]) == 64
    cells = json.loads((a / "cdp_map.json").read_text())["M"]
    assert len(cells) == m1["map"]["free_cells"]
    assert sorted(c for c, v in cells.items() if v > cdp["theta"]) == cdp["cells"]
    assert compile_map(SMALL, b, seed=4)["input_hash"] != m1["input_hash"]


def test_compile_map_overrides_and_rule(tmp_path: Path) -> None:
    tv = compile_map(SMALL, tmp_path / "tv", divergence="tv")["cdp"]
    assert tv["divergence"] == "tv" and "rule" in tv["theta_chosen_by"]
    assert tv["num_cdps"] <= 0.2 * 45
    given = compile_map(SMALL, tmp_path / "g", theta=15)["cdp"]
    assert given["theta"] == 15 and "given" in given["theta_chosen_by"]
    with pytest.raises(CdpInputError, match="below 4"):
        compile_map(SMALL, tmp_path / "x", theta=2)
    with pytest.raises(CdpInputError, match="unknown divergence"):
        compile_map(SMALL, tmp_path / "x", divergence="kl")
    assert not (tmp_path / "x").exists()


def test_compile_map_checks_the_spec_against_the_map(tmp_path: Path) -> None:
    spec = tmp_path / "s.yaml"
    spec.write_text(SPEC.read_text().replace("hide_at: c00_07", "hide_at: c00_06"))
    with pytest.raises(CdpInputError) as info:
        compile_map(SMALL, tmp_path / "out", spec_path=spec)
    err = info.value
    assert err.path == spec and err.line is not None and "c00_06" in err.message
    assert str(err).startswith(f"{spec}:{err.line}:")
    assert not (tmp_path / "out").exists()


# --- experiments -----------------------------------------------------------------------


def test_draws_are_a_prefix_and_shared_by_the_methods(small: Scenario) -> None:
    draws = ex.draw_episodes(small, 6, seed=5)
    assert ex.draw_episodes(small, 2, seed=5) == draws[:2]
    assert ex.draw_episodes(small, 6, seed=6) != draws
    for d in draws:
        assert d.starts[0].cell != d.starts[1].cell
    recs = ex.run_experiment(small, ["random-explore", "cdp"], draws[:2], seed=5)
    assert [(r.method, r.draw.episode) for r in recs] == [
        ("random-explore", 0),
        ("random-explore", 1),
        ("cdp", 0),
        ("cdp", 1),
    ]
    for r in recs:
        assert r.result.strategy == small.names[r.draw.strategy]
        assert r.result.start == r.draw.starts
    # episode k does not depend on what else ran
    again = ex.play(small, "cdp", draws[1], seed=5)
    assert again.result == recs[3].result


def test_results_shape() -> None:
    res = ex.results([], ["cdp"], {"domain": "x", "max_steps": 100, "seed": 0, "episodes": 0})
    assert res["methods"]["cdp"] == {
        "time_to_catch": {"mean": 0.0, "se": 0.0},
        "caught": 0,
        "episodes": 0,
    }
    assert "| cdp | 0 | 0 | 0.00 ± 0.00 |" in ex.markdown(res)


# --- commands --------------------------------------------------------------------------


def test_eval_command_is_deterministic_and_worker_independent(tmp_path: Path) -> None:
    args = [str(SMALL), "--episodes", "3", "--seed", "1"]
    assert cli("eval", *args, "--out", str(tmp_path / "a")) == 0
    assert cli("eval", *args, "--out", str(tmp_path / "b"), "--workers", "2") == 0
    a, b = tmp_path / "a", tmp_path / "b"
    assert sorted(p.name for p in a.iterdir()) == [
        ".cdp-output.json",
        "episodes.jsonl",
        "results.json",
        "results.md",
        "results.png",
    ]
    for name in ("results.json", "episodes.jsonl", "results.png"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    res = json.loads((a / "results.json").read_text())
    assert list(res["methods"]) == list(ex.METHODS) and res["config"]["episodes"] == 3
    for r in res["methods"].values():
        assert set(r) == {"time_to_catch", "caught", "episodes"} and r["episodes"] == 3
        assert 1 <= r["time_to_catch"]["mean"] <= 100 and r["time_to_catch"]["se"] >= 0
    lines = [json.loads(x) for x in (a / "episodes.jsonl").read_text().splitlines()]
    assert len(lines) == 9
    by_episode: dict[int, set] = {}
    for line in lines:
        assert len(line["trace"]) == line["steps"]
        assert line["caught"] == (line["trace"][-1]["hider"][0] == line["trace"][-1]["seeker"][0])
        by_episode.setdefault(line["episode"], set()).add(
            (line["strategy"], json.dumps(line["start"]))
        )
    assert all(len(v) == 1 for v in by_episode.values())  # same draw for every method
    assert "| cdp | 3 |" in (a / "results.md").read_text()


def test_eval_command_methods_and_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "one"
    assert (
        cli("eval", str(SMALL), "--episodes", "1", "--methods", "min-distance", "--out", str(out))
        == 0
    )
    assert list(json.loads((out / "results.json").read_text())["methods"]) == ["min-distance"]
    capsys.readouterr()
    assert cli("eval", str(SMALL), "--methods", "cdp,oracle", "--out", str(tmp_path / "x")) == 2
    err = capsys.readouterr().err
    assert "--methods" in err and "oracle" in err and err.count("\n") == 1
    assert cli("eval", str(SMALL), "--episodes", "0", "--out", str(tmp_path / "x")) == 2
    assert not (tmp_path / "x").exists()


def test_play_command_ascii_gif_and_json(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from PIL import Image

    gif = tmp_path / "ep.gif"
    assert (
        cli("play", str(SMALL), "--method", "cdp", "--seed", "1", "--trial", "2", "--gif", str(gif))
        == 0
    )
    text = capsys.readouterr().out
    assert "t=  0" in text and "belief:" in text and "legend:" in text
    assert "seeker c" in text and "hider c" in text
    assert text.index("legend:") < text.index("t=  0")  # the legend comes first
    with Image.open(gif) as img:
        frames = img.n_frames
    assert cli("play", str(SMALL), "--method", "cdp", "--seed", "1", "--trial", "2", "--json") == 0
    episode = json.loads(capsys.readouterr().out)
    assert frames == episode["steps"] + 1 and text.count("t=") == frames
    # play replays episode 2 of `cdp eval --seed 1`
    assert (
        cli(
            "eval",
            str(SMALL),
            "--episodes",
            "3",
            "--seed",
            "1",
            "--methods",
            "cdp",
            "--out",
            str(tmp_path / "ev"),
        )
        == 0
    )
    line = (tmp_path / "ev/episodes.jsonl").read_text().splitlines()[2]
    assert json.loads(line) == episode
    assert cli("play", str(SMALL), "--method", "nope") == 2


def test_eval_on_a_copied_map_folder_without_specs_fails_cleanly(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    folder = tmp_path / "domains/hide_and_seek/copy"
    shutil.copytree(SMALL, folder)
    assert cli("eval", str(folder), "--episodes", "1", "--out", str(tmp_path / "o")) == 2
    assert "copy.yaml" in capsys.readouterr().err
    specs = tmp_path / "htn_specs/hide_and_seek"
    specs.mkdir(parents=True)
    shutil.copy(SPEC, specs / "copy.yaml")
    assert (
        cli(
            "eval",
            str(folder),
            "--episodes",
            "1",
            "--methods",
            "random-explore",
            "--out",
            str(tmp_path / "o"),
        )
        == 0
    )
