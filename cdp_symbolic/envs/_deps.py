"""The ``envs`` extra (pettingzoo, gymnasium), imported only inside ``cdp_symbolic.envs``."""

from __future__ import annotations

from typing import Any

from cdp_symbolic.errors import CdpError

EXTRA = (
    "cdp_symbolic.envs needs the 'envs' extra (pettingzoo>=1.27, gymnasium 1.x): "
    "pip install -e '.[envs]'"
)


def require() -> tuple[Any, Any]:
    """``(gymnasium, pettingzoo)``, or a one-line :class:`CdpError` naming the extra."""
    try:
        import gymnasium
        import pettingzoo
    except ImportError as err:
        raise CdpError(f"{EXTRA} ({err.name} is missing)") from err
    return gymnasium, pettingzoo
