"""CC-HTN model, YAML loader and static checks against the grounded task."""

from cdp_symbolic.htn.loader import load_specs
from cdp_symbolic.htn.model import Goal, GoalSet, Node, NodeKind, chain, choice, clique, step
from cdp_symbolic.htn.validate import check_goals
from cdp_symbolic.layout import find_specs

__all__ = [
    "Goal",
    "GoalSet",
    "Node",
    "NodeKind",
    "chain",
    "check_goals",
    "choice",
    "clique",
    "find_specs",
    "load_specs",
    "step",
]
