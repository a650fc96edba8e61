"""The registry of collaborative robot methods, by the names the CLI accepts."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from cdp_symbolic.baselines.policies import (
    OraclePolicy,
    PassivePolicy,
    RhpPolicy,
    RobotPolicy,
    VanillaCdpPolicy,
)
from cdp_symbolic.planning.costs import CdpCost, DelegationCost, GeneralCost, IgmCost
from cdp_symbolic.planning.tree import TreeConfig
from cdp_symbolic.policies.bank import PolicyBank


@dataclass(frozen=True, slots=True)
class Method:
    """A named method: how to build its policy, and the tree it searches."""

    name: str
    description: str
    build: Callable[[PolicyBank], RobotPolicy]
    tree: TreeConfig = TreeConfig()


PAPER_TREE = TreeConfig(depth=4, robot_top=5, human_top=5)

METHODS: dict[str, Method] = {m.name: m for m in (
    Method("cdp", "ours, Eq. 11: l1 (1 - G(F)) + l2 (1 - cos(bel(H), bel(F)))",
           lambda bank: RhpPolicy(CdpCost(1.0, 10.0)), PAPER_TREE),
    Method("cdp-general", "ours, Alg. 1 form: l1 C_task - l2 M(s_leaf, H_leaf)",
           lambda bank: RhpPolicy(GeneralCost(bank, 1.0, 10.0)), PAPER_TREE),
    Method("generality-only", "ablation: l1 (1 - G(F))",
           lambda bank: RhpPolicy(CdpCost(1.0, 0.0)), PAPER_TREE),
    Method("similarity-only", "ablation: l2 (1 - cos(bel(H), bel(F)))",
           lambda bank: RhpPolicy(CdpCost(0.0, 10.0)), PAPER_TREE),
    Method("vanilla-cdp", "history-agnostic M(s, {}), greedy (the time-dependency ablation)",
           lambda bank: VanillaCdpPolicy("tv"), TreeConfig(depth=1, robot_top=None)),
    Method("igm", "Information Gain Maximization (Sadigh et al. 2016), depth 4",
           lambda bank: RhpPolicy(IgmCost(bank)), PAPER_TREE),
    Method("bayesian-delegation", "Bayesian Delegation (Wu et al. 2021), depth-2 tree",
           lambda bank: RhpPolicy(DelegationCost(bank)), TreeConfig(depth=2, robot_top=5)),
    Method("passive", "floor: the most likely goal's next step, or pass",
           lambda bank: PassivePolicy(), TreeConfig(depth=1)),
    Method("oracle", "ceiling: knows the goal, does its next step",
           lambda bank: OraclePolicy(), TreeConfig(depth=1)),
)}
