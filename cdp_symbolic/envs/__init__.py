"""PettingZoo and Gymnasium environments of both games (issue 23), in the ``envs`` extra.

* :class:`CollabEnv` (PettingZoo AEC, agents ``human`` and ``robot``) and
  :class:`RobotSeatEnv` (Gymnasium, the robot's seat beside the simulated human);
* :class:`HideSeekEnv` (PettingZoo AEC, agents ``hider`` and ``seeker``) and
  :class:`SeekerSeatEnv` (Gymnasium, the seeker's seat beside the simulated hider).

All four drive the sessions of :mod:`cdp_symbolic.session`, the episode loop of ``cdp
eval``. Importing this package registers ``cdp/Collab-v0`` (:class:`RobotSeatEnv`) and
``cdp/HideSeek-v0`` (:class:`SeekerSeatEnv`) with Gymnasium; any domain folder goes in
as a keyword: ``gymnasium.make("cdp/Collab-v0", domain_dir="domains/furniture")``.
``import cdp_symbolic`` imports none of this; without the extra, importing this package
raises one line naming it. Spaces, infos and rewards: ``docs/envs.md``.
"""

from __future__ import annotations

from cdp_symbolic.envs._deps import require

gymnasium, _pettingzoo = require()

from cdp_symbolic.envs.collab import PASS, CollabEnv, RobotSeatEnv  # noqa: E402
from cdp_symbolic.envs.hide_seek import MOVES, HideSeekEnv, SeekerSeatEnv  # noqa: E402

__all__ = [
    "IDS",
    "MOVES",
    "PASS",
    "CollabEnv",
    "HideSeekEnv",
    "RobotSeatEnv",
    "SeekerSeatEnv",
    "register",
]

IDS = {
    "cdp/Collab-v0": "cdp_symbolic.envs.collab:RobotSeatEnv",
    "cdp/HideSeek-v0": "cdp_symbolic.envs.hide_seek:SeekerSeatEnv",
}


def register() -> None:
    """Register the Gymnasium ids (done on import; again is a no-op)."""
    for env_id, entry in IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry, disable_env_checker=False)


register()
