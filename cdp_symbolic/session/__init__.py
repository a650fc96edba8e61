"""Live and simulated sessions, one turn at a time (issue 21): the one episode loop.

``cdp eval``, ``cdp play`` and a server (``cdp serve``) drive the same objects:
:class:`CollabSession` for the collaborative game, :class:`HideSeekSession` for
hide-and-seek; :func:`open_session` picks one for a domain folder. No I/O beyond
loading the domain, no printing.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from cdp_symbolic.session.collab import (
    CollabSession,
    IllegalMove,
    Proposal,
    Workbench,
    episode_rng,
    fit_ngram,
)
from cdp_symbolic.session.hide_seek import HideSeekSession

__all__ = [
    "CollabSession",
    "HideSeekSession",
    "IllegalMove",
    "Proposal",
    "Workbench",
    "episode_rng",
    "fit_ngram",
    "open_session",
]


def open_session(
    domain: str | Path | Any,
    method: str,
    options: Any = None,
    seed: int = 0,
    goal: str | int | None = None,
    simulated_human: bool = False,
    trial: int = 0,
    **kwargs: Any,
) -> CollabSession | HideSeekSession:
    """A session on ``domain``: a folder (the scenario as ``scenarios.registry.detect``
    picks it: a map folder loads its hide-and-seek scenario, any other the cooking
    domain), or what was loaded already (a ``Scenario``, or ``pipeline.load``'s
    domain). ``kwargs``: the session class's own keywords."""
    from cdp_symbolic.scenarios.hide_seek.game import Scenario

    if isinstance(domain, (str, Path)):
        from cdp_symbolic.scenarios.registry import detect

        if detect(domain).name == "hide-and-seek":
            from cdp_symbolic.scenarios.hide_seek.game import load_scenario

            domain = load_scenario(domain)
        else:
            from cdp_symbolic.compiler.pipeline import load

            domain = load(domain)
    if isinstance(domain, Scenario):
        return HideSeekSession(
            domain, method, options, seed, goal, simulated_human, trial, **kwargs
        )
    return CollabSession(domain, method, options, seed, goal, simulated_human, trial, **kwargs)
