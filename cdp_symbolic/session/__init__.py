"""Live and simulated sessions, one turn at a time (issue 21): the one episode loop.

``cdp eval``, ``cdp play`` and a server (``cdp serve``) drive the same objects:
:class:`CollabSession` for the collaborative game, :class:`HideSeekSession` for
hide-and-seek; :func:`open_session` picks one for a domain folder. No I/O, no printing.
"""

from __future__ import annotations

from cdp_symbolic.session.collab import (
    CollabSession,
    IllegalMove,
    Proposal,
    Workbench,
    episode_rng,
    fit_ngram,
)

__all__ = [
    "CollabSession",
    "IllegalMove",
    "Proposal",
    "Workbench",
    "episode_rng",
    "fit_ngram",
]
