"""Beliefs and Critical Decision Points: Bayes filter, divergences, M(s,H), CDP tables."""

from cdp_symbolic.inference.belief import Update, likelihoods, uniform, update, update_exact
from cdp_symbolic.inference.cdp import History, cdp_set, decisive_steps, informativeness, score
from cdp_symbolic.inference.divergence import DIVERGENCES, default_theta
from cdp_symbolic.inference.tracker import Tracker, Turn, parse_history

__all__ = [
    "DIVERGENCES",
    "History",
    "Tracker",
    "Turn",
    "Update",
    "cdp_set",
    "decisive_steps",
    "default_theta",
    "informativeness",
    "likelihoods",
    "parse_history",
    "score",
    "uniform",
    "update",
    "update_exact",
]
