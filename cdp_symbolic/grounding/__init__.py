"""Grounding: the PDDL model compiled into bitmask states and ground actions."""

from cdp_symbolic.grounding.ground import ground, ground_problem
from cdp_symbolic.grounding.task import GroundAction, GroundTask, format_step, iter_bits

__all__ = ["GroundAction", "GroundTask", "format_step", "ground", "ground_problem", "iter_bits"]
