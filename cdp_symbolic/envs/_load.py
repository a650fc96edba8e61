"""Loading a domain folder once per process: an env is built many times on one domain
(``seed_test`` builds two, a vectorised trainer many). The cache key holds every file's
size and modification time under the folder and its specs, so an edited file loads
afresh."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from cdp_symbolic.errors import CdpInputError

_CACHE: dict[tuple[str, str, tuple[tuple[str, int, int], ...]], Any] = {}
_CACHE_LIMIT = 8


def _stamp(*roots: Path) -> tuple[tuple[str, int, int], ...]:
    out = []
    for root in roots:
        if root.is_file():
            st = root.stat()
            out.append((str(root), st.st_size, st.st_mtime_ns))
        elif root.is_dir():
            for p in sorted(root.rglob("*")):
                if p.is_file():
                    st = p.stat()
                    out.append((str(p), st.st_size, st.st_mtime_ns))
    return tuple(out)


def load(path: str | Path | None, kind: str) -> Any:
    """``pipeline.load(path)`` (kind ``collab``) or ``load_scenario(path)`` (kind
    ``hide-seek``), cached while no file under the folder changes."""
    if path is None:
        raise CdpInputError(
            "expected a domain folder (domain_dir=... / map_dir=...), found none", param="path"
        )
    p = Path(path).resolve()
    if not p.is_dir():
        raise CdpInputError(f"expected a domain folder, found {str(path)!r}", param="path")
    from cdp_symbolic.layout import spec_candidates

    key = (kind, str(p), _stamp(p, *spec_candidates(p)))
    got = _CACHE.get(key)
    if got is None:
        if kind == "collab":
            from cdp_symbolic.compiler.pipeline import load as load_domain

            got = load_domain(p, parse_up=False)
        else:
            from cdp_symbolic.scenarios.hide_seek.game import load_scenario

            got = load_scenario(p)
        if len(_CACHE) >= _CACHE_LIMIT:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = got
    return got
