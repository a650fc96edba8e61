"""CC-HTN model, YAML loader and static checks against the grounded task."""

from cdp_symbolic.htn.loader import find_specs, load_specs
from cdp_symbolic.htn.model import Goal, GoalSet, Node, NodeKind, chain, choice, clique, step
from cdp_symbolic.htn.validate import check_goals

__all__ = ["Goal", "GoalSet", "Node", "NodeKind", "chain", "check_goals", "choice", "clique",
           "find_specs", "load_specs", "step"]
