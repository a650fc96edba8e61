"""The scenario registry: which pipeline a domain folder belongs to, and its commands.

``detect(folder)`` picks the entry whose marker the folder holds (hide-and-seek: a
``map.txt``), else the default (cooking). Each entry names its ``compile``, ``evaluate``
and ``play`` entry points as ``module:function`` strings: the handlers live in
``cdp_symbolic.commands`` (they print), so they are imported on first call, and
importing the registry loads nothing above ``scenarios``.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import argparse

MAP_FILE = "map.txt"


@dataclass(frozen=True, slots=True)
class EntryPoint:
    """A ``module:function`` that takes the parsed args and returns the exit code."""

    ref: str

    def load(self) -> Callable[[argparse.Namespace], int]:
        module, _, name = self.ref.partition(":")
        return getattr(importlib.import_module(module), name)

    def __call__(self, args: argparse.Namespace) -> int:
        return self.load()(args)


@dataclass(frozen=True, slots=True)
class ScenarioEntry:
    """One pipeline: its folder marker (``None``: the default) and its three commands."""

    name: str
    description: str
    example: str  # a domain folder of this scenario, relative to the repository
    marker: Callable[[Path], bool] | None
    compile: EntryPoint
    evaluate: EntryPoint
    play: EntryPoint


def _has_map(folder: Path) -> bool:
    return (folder / MAP_FILE).is_file()


_COMMANDS = "cdp_symbolic.commands"

SCENARIOS: dict[str, ScenarioEntry] = {
    "cooking": ScenarioEntry(
        name="cooking",
        description="collaborative turn-taking over PDDL + CC-HTN recipes",
        example="domains/kitchen",
        marker=None,
        compile=EntryPoint(f"{_COMMANDS}.compile:compile_cooking"),
        evaluate=EntryPoint(f"{_COMMANDS}.evaluate:run_collaborative"),
        play=EntryPoint(f"{_COMMANDS}.play:play_collaborative"),
    ),
    "hide-and-seek": ScenarioEntry(
        name="hide-and-seek",
        description=f"a seeker steering a hider on a grid map (a folder with {MAP_FILE})",
        example="domains/hide_and_seek/small-dense-room",
        marker=_has_map,
        compile=EntryPoint(f"{_COMMANDS}.hide_seek_eval:compile_hide_and_seek"),
        evaluate=EntryPoint(f"{_COMMANDS}.hide_seek_eval:run_hide_and_seek"),
        play=EntryPoint(f"{_COMMANDS}.hide_seek_eval:play_hide_and_seek"),
    ),
}
DEFAULT = "cooking"


def detect(folder: str | Path) -> ScenarioEntry:
    """The entry whose marker ``folder`` holds, else the default (cooking)."""
    path = Path(folder)
    for entry in SCENARIOS.values():
        if entry.marker is not None and entry.marker(path):
            return entry
    return SCENARIOS[DEFAULT]
