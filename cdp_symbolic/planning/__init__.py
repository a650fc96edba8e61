"""Receding-horizon planning over the grounded PDDL task, and its cost terms."""

from cdp_symbolic.planning.costs import CdpCost, DelegationCost, GeneralCost, IgmCost
from cdp_symbolic.planning.rhp import Plan, Root, search
from cdp_symbolic.planning.tree import Expander, HumanModel, Move, Node, TreeConfig

__all__ = [
    "CdpCost",
    "DelegationCost",
    "Expander",
    "GeneralCost",
    "HumanModel",
    "IgmCost",
    "Move",
    "Node",
    "Plan",
    "Root",
    "TreeConfig",
    "search",
]
