"""Write ``requirements.lock``: exact pins of everything ``.[dev,ray,serve,envs,hddl]`` needs.

    python tools/lock.py > requirements.lock

The pins are the versions installed in this environment (where CI passed), found by
walking the project's requirements and theirs, extras and environment markers included,
through the installed distributions' metadata. ``.ci/run`` installs from the lock with
``pip install -r requirements.lock`` before the project itself (``--no-deps``).
Check a fresh resolution agrees with ``pip install --dry-run -r requirements.lock``.
"""

from __future__ import annotations

import sys
import tomllib
from importlib import metadata
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

EXTRAS = ("dev", "ray", "serve", "envs", "hddl")


def closure(reqs: list[Requirement]) -> dict[str, str]:
    """name -> installed version for every requirement and its dependencies."""
    pins: dict[str, str] = {}
    todo = list(reqs)
    seen: set[tuple[str, frozenset[str]]] = set()
    while todo:
        req = todo.pop()
        key = (canonicalize_name(req.name), frozenset(req.extras))
        if key in seen:
            continue
        seen.add(key)
        dist = metadata.distribution(req.name)
        if not req.specifier.contains(dist.version, prereleases=True):
            raise SystemExit(f"installed {req.name} {dist.version} does not satisfy {req}")
        pins[key[0]] = dist.version
        for text in dist.requires or []:
            sub = Requirement(text)
            extras = ("", *req.extras)
            if sub.marker is None or any(sub.marker.evaluate({"extra": e}) for e in extras):
                todo.append(sub)
    return pins


def main() -> None:
    project = tomllib.loads(Path("pyproject.toml").read_text())["project"]
    reqs = [Requirement(t) for t in project["dependencies"]]
    for extra in EXTRAS:
        reqs += [Requirement(t) for t in project["optional-dependencies"][extra]]
    pins = closure(reqs)
    pins.pop(canonicalize_name(project["name"]), None)
    out = sys.stdout
    out.write(
        '# exact pins for `pip install -e ".[' + ",".join(EXTRAS) + ']"`: the versions CI '
        "passed with\n# regenerate: python tools/lock.py > requirements.lock\n"
    )
    for name in sorted(pins):
        # a local label (torch's "+cpu") is dropped: pip takes the CPU build it finds
        out.write(f"{name}=={pins[name].split('+')[0]}\n")


if __name__ == "__main__":
    main()
