"""The registry of collaborative robot methods, by the names the CLI accepts."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from cdp_symbolic.baselines.expectimax import ExpectimaxPolicy
from cdp_symbolic.baselines.original import BdOriginalPolicy, IgmOriginalPolicy
from cdp_symbolic.baselines.policies import (
    OraclePolicy,
    PassivePolicy,
    RhpPolicy,
    RobotPolicy,
    VanillaCdpPolicy,
)
from cdp_symbolic.planning.costs import CostOptions, DelegationCost, GeneralCost, IgmCost
from cdp_symbolic.planning.expectimax import ExpectConfig, LeafTerm
from cdp_symbolic.planning.tree import HumanModel, TreeConfig
from cdp_symbolic.policies.bank import PolicyBank


@dataclass(frozen=True, slots=True)
class Method:
    """A named method: how to build its policy (under the study's cost options), and
    the tree it searches."""

    name: str
    description: str
    make: Callable[[PolicyBank, CostOptions], RobotPolicy]
    tree: TreeConfig = TreeConfig()
    # how the human's replies are weighed when not by the tree's human top-k and
    # human model (expectimax: every reply, exactly); None: by the tree
    human: str | None = None

    def build(self, bank: PolicyBank, options: CostOptions = CostOptions()) -> RobotPolicy:  # noqa: B008
        return self.make(bank, options)


PAPER_TREE = TreeConfig(depth=4, robot_top=5, human_top=5)
# gym-cooking's delegator plans over every action of the agent, and predicts the other
# agent by planning for its most likely subtask: full robot width, the MAP goal's reply
BD_TREE = TreeConfig(depth=2, robot_top=None, human_top=1, human_model=HumanModel.MAP)

EXACT_REPLIES = f"every reply, exactly (to {ExpectConfig().coverage:.0%} of the mass)"

METHODS: dict[str, Method] = {
    m.name: m
    for m in (
        Method(
            "cdp",
            "ours, Eq. 11: l1 (1 - G(F)) + l2 (1 - cos(bel(H), bel(F)))",
            lambda bank, o: RhpPolicy(o.cdp(1.0, 10.0)),
            PAPER_TREE,
        ),
        Method(
            "cdp-general",
            "ours, Alg. 1 form: l1 C_task - l2 M(s_leaf, H_leaf)",
            lambda bank, o: RhpPolicy(GeneralCost(bank, *o.weights(1.0, 10.0))),
            PAPER_TREE,
        ),
        Method(
            "generality-only",
            "ablation: l1 (1 - G(F))",
            lambda bank, o: RhpPolicy(o.cdp(1.0, 0.0)),
            PAPER_TREE,
        ),
        Method(
            "similarity-only",
            "ablation: l2 (1 - cos(bel(H), bel(F)))",
            lambda bank, o: RhpPolicy(o.cdp(0.0, 10.0)),
            PAPER_TREE,
        ),
        Method(
            "vanilla-cdp",
            "history-agnostic M(s, {}), greedy (the time-dependency ablation)",
            lambda bank, o: VanillaCdpPolicy("tv"),
            TreeConfig(depth=1, robot_top=None),
        ),
        Method(
            "igm-best-leaf",
            "information gain at the best leaf of a depth-4 tree, 1:1 with "
            "the MAP goal's fit (the simple IGM; formerly 'igm')",
            lambda bank, o: RhpPolicy(IgmCost(bank)),
            PAPER_TREE,
        ),
        Method(
            "igm-original",
            "IGM after Sadigh et al. 2016: expectimax over the human's "
            "replies, 100 x expected entropy reduction + task reward, depth 4",
            lambda bank, o: IgmOriginalPolicy(),
            PAPER_TREE,
        ),
        Method(
            "recursive-bayes",
            "exact recursive Bayes filter + a depth-2 count of the MAP "
            "goal's steps (formerly 'bayesian-delegation')",
            lambda bank, o: RhpPolicy(DelegationCost(bank)),
            TreeConfig(depth=2, robot_top=5),
        ),
        Method(
            "bd-original",
            "Bayesian Delegation after gym-cooking (Wu et al. 2021): "
            "Boltzmann beta = 1.3 likelihood, spatial prior, depth-2 plan for the MAP goal",
            lambda bank, o: BdOriginalPolicy(),
            BD_TREE,
        ),
        Method(
            "expect-entropy",
            "expectimax over the exact human replies: E[wasted robot "
            "steps] + lam E[posterior entropy at the leaf], lam = 1 (--lambda2), depth 4",
            lambda bank, o: ExpectimaxPolicy(
                ExpectConfig(o.weights(1.0, 1.0)[1], LeafTerm.ENTROPY)
            ),
            PAPER_TREE,
            EXACT_REPLIES,
        ),
        Method(
            "expect-cdp",
            "expectimax over the exact human replies: E[wasted robot steps] "
            "+ lam E[-M(s_leaf, H_leaf)], lam = 1 (--lambda2), depth 4",
            lambda bank, o: ExpectimaxPolicy(ExpectConfig(o.weights(1.0, 1.0)[1], LeafTerm.CDP)),
            PAPER_TREE,
            EXACT_REPLIES,
        ),
        Method(
            "passive",
            "floor: the most likely goal's next step, or pass",
            lambda bank, o: PassivePolicy(),
            TreeConfig(depth=1),
        ),
        Method(
            "oracle",
            "ceiling: knows the goal, does its next step",
            lambda bank, o: OraclePolicy(),
            TreeConfig(depth=1),
        ),
    )
}

# old names -> what they are now; the command layer prints a one-line notice
ALIASES: dict[str, str] = {"igm": "igm-best-leaf", "bayesian-delegation": "recursive-bayes"}


def resolve(name: str) -> tuple[str, str | None]:
    """The registry name for ``name`` and, for an old alias, the notice to show."""
    new = ALIASES.get(name)
    if new is None:
        return name, None
    return new, f"note: method {name!r} is now called {new!r} (see docs/methods.md)"


def get(name: str) -> Method:
    """A method by its name or an old alias (no notice: library code never prints)."""
    return METHODS[resolve(name)[0]]
