"""cdp_symbolic: steer a human to Critical Decision Points with PDDL + CC-HTNs.

The pipeline (one package per stage, lower never imports higher)::

    pddl -> grounding -> htn -> policies -> inference -> planning
         -> scenarios/baselines -> evaluation -> learning

Hide-and-seek (``scenarios/hide_seek``) is a second pipeline beside that one, not a
stage of it: map -> grounded grid -> world and views -> hider strategies -> CDP map ->
seekers -> episodes -> its own results, tables and chart. It shares the PDDL reader,
``grounding``, the divergences, CDP sets and the Bayes filter of ``inference``,
``evaluation.metrics``, ``artifacts``, ``timing`` and ``errors``; it has its own policies
(strategies), planner, episode loop and report. ``scenarios.registry.SCENARIOS`` says
which pipeline a domain folder belongs to, and the commands dispatch on it.

``import cdp_symbolic`` loads neither torch nor pddlgym.
"""

from cdp_symbolic.errors import CdpError, CdpInputError

__all__ = ["CdpError", "CdpInputError", "__version__"]
__version__ = "0.1.0"
