"""Collaborative robot methods: ours (via planning) and the paper's baselines."""

from cdp_symbolic.baselines.policies import Context, Decision, RobotPolicy
from cdp_symbolic.baselines.registry import METHODS, Method

__all__ = ["METHODS", "Context", "Decision", "Method", "RobotPolicy"]
