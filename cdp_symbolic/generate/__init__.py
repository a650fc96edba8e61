"""Families of synthetic task domains (``cdp generate``): PDDL + CC-HTN specs from
parameters, drawn or enumerated deterministically from a seed (``docs/generate.md``)."""

from __future__ import annotations

import itertools
import random
from typing import Any

from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.generate.build import MAX_BLOCKING_STEPS, Generated, build
from cdp_symbolic.generate.family import PARAMS, Family, load_family

__all__ = ["PARAMS", "Family", "Generated", "build", "draw_params", "generate", "load_family"]


def draw_params(family: Family) -> list[dict[str, Any]]:
    """Each domain's parameters: a function of the family (its seed) alone.

    ``draw``: domain ``i`` draws each parameter uniformly from its values with
    ``random.Random("cdp-generate:<seed>:<i>")`` (string seeds hash with SHA-512: the
    same on every platform and Python >= 3.2); a draw past the blocking bound is drawn
    again from the same stream. ``enumerate``: the grid's points in
    order (the last parameter fastest), the first ``count`` of them. ``epsilon`` (the
    human noise a study runs the domain with) is drawn from its own stream
    (``...:<i>:epsilon``) and enumerated last; it is recorded, not built.
    """
    keys = [k for k, _ in family.values]
    if family.mode == "enumerate":
        points = list(
            itertools.islice(
                itertools.product(*(v for _, v in family.values), family.epsilon), family.count
            )
        )
        if len(points) < family.count:
            raise CdpInputError(
                f"count: the grid has {len(points)} points, fewer than count {family.count}",
                path=None,
            )
        out = [dict(zip(keys, pt[:-1], strict=True)) for pt in points]
        return [{**p, "epsilon": pt[-1]} for p, pt in zip(out, points, strict=True)]
    out = []
    for i in range(family.count):
        rng = random.Random(f"cdp-generate:{family.seed}:{i}")
        for _ in range(REDRAWS):
            p = {k: vs[rng.randrange(len(vs))] for k, vs in family.values}
            if feasible(p):
                break
        else:
            raise CdpInputError(
                f"domain {i}: {REDRAWS} draws in a row broke the blocking bound "
                f"(at most {MAX_BLOCKING_STEPS} distinct steps with blocking); narrow the ranges"
            )
        eps = random.Random(f"cdp-generate:{family.seed}:{i}:epsilon")
        out.append({**p, "epsilon": family.epsilon[eps.randrange(len(family.epsilon))]})
    return out


#: draws of one domain's parameters before the family is refused (a draw with
#: ``blocking`` past :data:`MAX_BLOCKING_STEPS` steps is drawn again, from the same stream)
REDRAWS = 1000


def feasible(p: dict[str, Any]) -> bool:
    return not p["blocking"] or domain_steps(p) <= MAX_BLOCKING_STEPS


def goal_steps(p: dict[str, Any]) -> int:
    """Steps of one linearization of one goal."""
    return (
        p["prefix"]
        + p["specific"]
        + p["human_only"]
        + p["choices"]
        + 2 * p["enabling"]
        + 3 * p["blocking"]
    )


def domain_steps(p: dict[str, Any]) -> int:
    """Distinct steps of the domain (the goals' steps, shared ones once)."""
    own = p["specific"] + p["human_only"] + 2 * p["enabling"] + 3 * p["blocking"]
    return p["prefix"] + 2 * p["choices"] + p["goals"] * own


def generate(family: Family) -> list[Generated]:
    """Every domain of the family, named ``<family>-<i>`` (i zero-padded)."""
    width = len(str(family.count - 1))
    out = []
    for i, p in enumerate(draw_params(family)):
        name = f"{family.name}-{i:0{width}d}"
        if not feasible(p):
            raise CdpInputError(
                f"domain {name} ({', '.join(f'{k}={v}' for k, v in p.items())}): with "
                f"blocking the domain may hold at most {MAX_BLOCKING_STEPS} distinct steps, "
                f"found {domain_steps(p)} (the compile searches every position of a "
                "non-monotone domain); narrow the ranges"
            )
        out.append(build(name, p))
    return out
