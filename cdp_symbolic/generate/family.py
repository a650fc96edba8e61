"""A family file: which synthetic domains ``cdp generate`` writes.

```yaml
name: small            # prefix of every domain's name (letters, digits, - and _)
seed: 0                # draws are a function of (seed, index) alone
count: 6               # how many domains
mode: draw             # draw (default): each parameter drawn per domain;
                       # enumerate: the grid of every parameter's values, in order
params:                # each a list of integers, or {min: a, max: b} (inclusive)
  goals: [2, 3]
  prefix: {min: 0, max: 3}
  ...
```

Read with the spec loader's bounded reader (:mod:`cdp_symbolic.textfile`,
:func:`cdp_symbolic.htn.yamlread.compose`); every error is one located line.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import yaml
from yaml.constructor import SafeConstructor

from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.htn.yamlread import MAX_SPEC_BYTES, Ctx, compose, describe
from cdp_symbolic.textfile import read_text

#: parameter -> (smallest, largest value, default). Bounds keep every domain small
#: enough for the compile's exhaustive dead-end search and for ``cdp diagnose``.
PARAMS: dict[str, tuple[int, int, int]] = {
    "goals": (2, 6, 3),  # number of goals
    "prefix": (0, 8, 2),  # shared-prefix length (steps every goal starts with)
    "clique": (1, 4, 1),  # clique width of the prefix (1: a chain)
    "choices": (0, 3, 0),  # choice nodes per goal (two shared alternatives each)
    "specific": (1, 6, 2),  # goal-specific steps (either agent)
    "human_only": (0, 3, 0),  # goal-specific steps only the human can do
    "enabling": (0, 1, 0),  # 1: each goal has an either-agent step that enables a human-only one
    "blocking": (0, 1, 0),  # 1: each goal's gated step closes a step of the next goal
}
#: run parameters recorded in params.json, not built into the domain: the human noise
#: epsilon that a study passes to ``cdp eval --epsilon`` (values in [0, 1])
RUN_PARAMS: dict[str, float] = {"epsilon": 0.0}
MAX_COUNT = 1000
MAX_GRID = 100_000
MODES = ("draw", "enumerate")
TOP_KEYS = ("name", "seed", "count", "mode", "params", "description")
_FLOAT = "tag:yaml.org,2002:float"
_NAME = re.compile(r"^[a-z][a-z0-9_-]{0,39}$")


@dataclass(frozen=True, slots=True)
class Family:
    name: str
    seed: int
    count: int
    mode: str
    values: tuple[tuple[str, tuple[int, ...]], ...]  # parameter -> its allowed values
    description: str = ""
    epsilon: tuple[float, ...] = (0.0,)  # the human noise values (RUN_PARAMS)


def load_family(path: Path | str) -> Family:
    path = Path(path)
    text = read_text(path, limit=MAX_SPEC_BYTES, what="family file")
    doc = compose(text, path)
    if doc is None:
        raise CdpInputError(
            "empty family file: expected a mapping with 'name', 'seed', 'count' and 'params'",
            path=path,
            line=1,
            col=1,
        )
    c = Ctx(path, text)
    top = _known(c, doc, "the family", TOP_KEYS)
    for key in ("name", "seed", "count", "params"):
        if key not in top:
            raise c.err(doc, f"the family needs a top-level {key!r}")
    name_node = top["name"][1]
    name = c.scalar(name_node, "the family's name")
    if not _NAME.match(name):
        raise c.err(
            name_node,
            "expected a name of lower-case letters, digits, '-' and '_' "
            f"(at most 40, starting with a letter), found {name!r}",
        )
    seed = _int(c, top["seed"][1], "seed", 0, 2**63 - 1)
    count = _int(c, top["count"][1], "count", 1, MAX_COUNT)
    mode = "draw"
    if "mode" in top:
        mode_node = top["mode"][1]
        mode = c.scalar(mode_node, "a mode")
        if mode not in MODES:
            raise c.err(mode_node, f"expected mode draw or enumerate, found {mode!r}")
    params_node = top["params"][1]
    given = _known(c, params_node, "params", (*PARAMS, *RUN_PARAMS))
    values = []
    for key, (lo, hi, default) in PARAMS.items():
        if key in given:
            values.append((key, _values(c, given[key][1], key, lo, hi)))
        else:
            values.append((key, (default,)))
    grid = 1
    for _, vs in values:
        grid *= len(vs)
    if mode == "enumerate" and grid > MAX_GRID:
        raise c.err(
            params_node, f"the grid has {grid:,} points, more than the {MAX_GRID:,} allowed"
        )
    epsilon = (RUN_PARAMS["epsilon"],)
    if "epsilon" in given:
        epsilon = _probabilities(c, given["epsilon"][1], "epsilon")
        grid *= len(epsilon)
        if mode == "enumerate" and grid > MAX_GRID:
            raise c.err(
                params_node, f"the grid has {grid:,} points, more than the {MAX_GRID:,} allowed"
            )
    description = ""
    if "description" in top:
        description = c.scalar(top["description"][1], "a description")
    return Family(name, seed, count, mode, tuple(values), description, epsilon)


def _probabilities(c: Ctx, node: yaml.Node, key: str) -> tuple[float, ...]:
    import math

    items = c.seq(node, key) if isinstance(node, yaml.SequenceNode) else [node]
    if not items:
        raise c.err(node, f"{key}: expected at least one value, found an empty list")
    out: list[float] = []
    for n in items:
        if not (c.is_int(n) or (isinstance(n, yaml.ScalarNode) and n.tag == _FLOAT)):
            raise c.err(n, f"{key}: expected a number in [0, 1], found {describe(n)}")
        v = float(SafeConstructor().construct_object(n))
        if not (math.isfinite(v) and 0.0 <= v <= 1.0):
            raise c.err(n, f"{key}: expected a number in [0, 1], found {n.value}")
        if v in out:
            raise c.err(n, f"{key}: value {n.value} is listed twice")
        out.append(v)
    return tuple(out)


def _known(
    c: Ctx, node: yaml.Node, what: str, known: tuple[str, ...]
) -> dict[str, tuple[yaml.Node, yaml.Node]]:
    from cdp_symbolic.errors import suggest

    out = c.mapping(node, what)
    for key, (k, _) in out.items():
        if key not in known:
            raise c.err(
                k,
                f"unknown key {key!r} in {what}; expected one of {', '.join(known)}",
                hint=suggest(key, list(known)),
            )
    return out


def _int(c: Ctx, node: yaml.Node, what: str, lo: int, hi: int) -> int:
    if not c.is_int(node):
        raise c.err(node, f"{what}: expected an integer in [{lo}, {hi}], found {describe(node)}")
    v = c.integer(node)
    if not lo <= v <= hi:
        raise c.err(node, f"{what}: expected an integer in [{lo}, {hi}], found {v}")
    return v


def _values(c: Ctx, node: yaml.Node, key: str, lo: int, hi: int) -> tuple[int, ...]:
    if isinstance(node, yaml.MappingNode):
        m = _known(c, node, key, ("min", "max"))
        for k in ("min", "max"):
            if k not in m:
                raise c.err(node, f"{key}: a range needs both 'min' and 'max'")
        a = _int(c, m["min"][1], f"{key}.min", lo, hi)
        b = _int(c, m["max"][1], f"{key}.max", lo, hi)
        if a > b:
            raise c.err(m["max"][1], f"{key}: expected max >= min ({a}), found {b}")
        return tuple(range(a, b + 1))
    items = c.seq(node, key) if isinstance(node, yaml.SequenceNode) else [node]
    if not items:
        raise c.err(node, f"{key}: expected at least one value, found an empty list")
    out: list[int] = []
    for n in items:
        v = _int(c, n, key, lo, hi)
        if v in out:
            raise c.err(n, f"{key}: value {v} is listed twice")
        out.append(v)
    return tuple(out)
