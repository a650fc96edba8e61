"""The scenario registry: each entry detects its own folder, and the CLI reaches its commands."""

from __future__ import annotations

import argparse
import importlib
import json
from pathlib import Path

import pytest

from cdp_symbolic.cli import _run
from cdp_symbolic.scenarios.registry import DEFAULT, SCENARIOS, EntryPoint, detect

COMMANDS = ("compile", "evaluate", "play")


def test_every_entry_detects_its_own_example_and_no_other(root: Path) -> None:
    assert DEFAULT in SCENARIOS
    for name, entry in SCENARIOS.items():
        assert entry.name == name
        folder = root / entry.example
        assert folder.is_dir(), entry.example
        assert detect(folder) is entry
        assert detect(str(folder)) is entry
        others = [o for o in SCENARIOS.values() if o is not entry]
        assert all(detect(root / o.example) is not entry for o in others)
        if entry.marker is not None:
            assert entry.marker(folder)
            assert not any(entry.marker(root / o.example) for o in others)


def test_only_the_default_has_no_marker() -> None:
    assert [n for n, e in SCENARIOS.items() if e.marker is None] == [DEFAULT]


def test_every_entry_point_is_a_public_command_handler() -> None:
    for entry in SCENARIOS.values():
        for command in COMMANDS:
            ep: EntryPoint = getattr(entry, command)
            module, _, name = ep.ref.partition(":")
            assert module.startswith("cdp_symbolic.commands."), ep.ref
            assert not name.startswith("_"), ep.ref
            assert callable(ep.load()), ep.ref


def _argv(scenario: str, command: str, root: Path, tmp: Path) -> list[str]:
    folder = str(root / SCENARIOS[scenario].example)
    small = {
        ("cooking", "compile"): [
            "compile",
            folder,
            "--no-fd",
            "--samples",
            "5",
            "--check-limit",
            "100",
            "--cdp-limit",
            "100",
            "--json",
        ],
        ("cooking", "evaluate"): [
            "eval",
            folder,
            "--goals",
            "Plain Oatmeal",
            "--methods",
            "cdp",
            "--trials",
            "1",
        ],
        ("cooking", "play"): ["play", folder, "--goal", "Plain Oatmeal", "--json"],
        ("hide-and-seek", "compile"): ["compile", folder, "--json"],
        ("hide-and-seek", "evaluate"): ["eval", folder, "--methods", "cdp", "--episodes", "1"],
        ("hide-and-seek", "play"): ["play", folder, "--json"],
    }[scenario, command]
    return [*small, "--out", str(tmp / "out")] if command != "play" else small


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_the_cli_reaches_each_entry_point(
    scenario: str,
    command: str,
    root: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture,
) -> None:
    ep: EntryPoint = getattr(SCENARIOS[scenario], command)
    module, _, name = ep.ref.partition(":")
    mod = importlib.import_module(module)
    handler = getattr(mod, name)
    calls: list[str] = []

    def spy(args: argparse.Namespace) -> int:
        calls.append(args.domain_dir)
        return handler(args)

    monkeypatch.setattr(mod, name, spy)
    assert _run(_argv(scenario, command, root, tmp_path), None) == 0
    assert calls == [str(root / SCENARIOS[scenario].example)]
    out = capsys.readouterr().out
    if command == "evaluate":
        assert (tmp_path / "out" / "results.json").is_file()
    else:
        assert isinstance(json.loads(out), dict)
