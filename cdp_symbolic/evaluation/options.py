"""The collaborative study's factors as one value (issue 15, item 1).

Every open choice of the paper that changes what the robot does is a named field
here, with today's behaviour as the default, so that ``cdp eval``, ``cdp sweep`` and
the Python API pass one frozen ``EvalOptions`` instead of loose keyword arguments.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from enum import Enum
from typing import Any

from cdp_symbolic.errors import CdpInputError, suggest
from cdp_symbolic.planning.costs import CostOptions, GScale, Informativeness
from cdp_symbolic.planning.tree import HumanModel, Ties, TreeConfig, Width
from cdp_symbolic.scenarios.collab import Switching

__all__ = ["EvalOptions", "GScale", "HumanModel", "Informativeness", "Ties", "Width"]


_ENUMS: dict[str, type[Enum]] = {
    "informativeness": Informativeness,
    "g_scale": GScale,
    "ties": Ties,
    "width": Width,
    "human_model": HumanModel,
}


_SWITCHING = ("hazard", "switch_prob", "switch_at", "max_switches")


@dataclass(frozen=True, slots=True)
class EvalOptions:
    """One configuration of the collaborative study; the defaults are today's behaviour.

    ``lambda1``/``lambda2`` = None and ``human_model`` = None keep each method's own
    weights and tree. The simulated human switches goal with ``switch_prob`` per turn
    or at its ``switch_at``-th turn (at most ``max_switches``); ``hazard`` is the
    filter's assumed switch probability (None: ``switch_prob``, see :meth:`filter_hazard`).
    """

    informativeness: Informativeness = Informativeness.SIMILARITY
    g_scale: GScale = GScale.PROBABILITY
    ties: Ties = Ties.ORDER
    width: Width = Width.BELIEF
    epsilon: float = 0.0
    lambda1: float | None = None
    lambda2: float | None = None
    human_model: HumanModel | None = None
    hazard: float | None = None
    switch_prob: float = 0.0
    switch_at: int | None = None
    max_switches: int = 1

    def __post_init__(self) -> None:
        if not 0.0 <= self.epsilon <= 1.0:
            raise CdpInputError(f"epsilon must lie in [0, 1], got {self.epsilon}")
        for name in ("lambda1", "lambda2"):
            v = getattr(self, name)
            if v is not None and v < 0:
                raise CdpInputError(f"{name} must be >= 0, got {v}")
        for name in ("hazard", "switch_prob"):
            v = getattr(self, name)
            if v is not None and not 0.0 <= v <= 1.0:
                raise CdpInputError(f"{name} must lie in [0, 1], got {v}")
        if self.switch_at is not None and self.switch_at < 1:
            raise CdpInputError(f"switch_at must be >= 1, got {self.switch_at}")
        if self.max_switches < 0:
            raise CdpInputError(f"max_switches must be >= 0, got {self.max_switches}")

    @property
    def filter_hazard(self) -> float:
        """The hazard every collaborative method's filter and tree assume: ``hazard``,
        else ``switch_prob`` (0 when the human keeps one goal)."""
        return self.switch_prob if self.hazard is None else self.hazard

    def switching(self) -> Switching:
        """The simulated human's goal changes."""
        return Switching(self.switch_prob, self.switch_at, self.max_switches)

    @classmethod
    def from_mapping(cls, d: Mapping[str, Any]) -> EvalOptions:
        """Options from plain keys and values (a study file's cell, JSON); keys may use
        ``-`` or ``_``. Unknown keys or values raise CdpInputError with a hint."""
        names = [f.name for f in fields(cls)]
        kwargs: dict[str, Any] = {}
        for raw_key, value in d.items():
            key = str(raw_key).replace("-", "_")
            if key not in names:
                raise CdpInputError(
                    f"unknown option {raw_key!r}; known: {', '.join(names)}",
                    hint=suggest(key, names),
                )
            kwargs[key] = _coerce(key, value)
        return cls(**kwargs)

    def cost_options(self) -> CostOptions:
        """The Eq. 11 choices, as the planning layer takes them."""
        return CostOptions(self.informativeness, self.g_scale, self.lambda1, self.lambda2)

    def tree(self, base: TreeConfig) -> TreeConfig:
        """A method's own tree under these options: the width rule (``belief`` keeps the
        method's top-B; a full-width tree stays full), the tie rule, the human model."""
        tree = replace(base, width=self.width, ties=self.ties)
        if self.human_model is not None:
            tree = replace(tree, human_model=self.human_model)
        return tree

    def needs_ngram(self, base: TreeConfig) -> bool:
        tree = self.tree(base)
        return tree.human_model is HumanModel.NGRAM or (
            tree.width is Width.NGRAM and tree.robot_top is not None
        )

    def to_json(self) -> dict[str, Any]:
        """Plain values, the inverse of ``from_mapping``. The goal-switching fields appear
        only when they differ from their defaults, so that a study without switches keeps
        its bytes."""
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in _SWITCHING and v == f.default:
                continue
            out[f.name] = v.value if isinstance(v, Enum) else v
        return out


def _coerce(key: str, value: Any) -> Any:
    enum = _ENUMS.get(key)
    if enum is not None:
        if value is None and key == "human_model":
            return None
        if isinstance(value, enum):
            return value
        allowed = [e.value for e in enum]
        if str(value) not in allowed:
            raise CdpInputError(
                f"option {key}: unknown value {value!r}; choose from {', '.join(allowed)}",
                hint=suggest(str(value), allowed),
            )
        return enum(str(value))
    if value is None and key in ("lambda1", "lambda2", "hazard", "switch_at"):
        return None
    if isinstance(value, bool):
        raise CdpInputError(f"option {key}: expected a number, got {value!r}")
    try:
        if key in ("switch_at", "max_switches"):
            if float(value) != int(float(value)):
                raise ValueError(value)
            return int(float(value))
        return float(value)
    except (TypeError, ValueError) as err:
        raise CdpInputError(f"option {key}: expected a number, got {value!r}") from err
