"""cdp_symbolic: steer a human to Critical Decision Points with PDDL + CC-HTNs.

The pipeline (one package per stage, lower never imports higher)::

    pddl -> grounding -> htn -> policies -> inference -> planning
         -> scenarios/baselines -> evaluation -> learning

``import cdp_symbolic`` loads neither torch nor pddlgym.
"""

from cdp_symbolic.errors import CdpError, CdpInputError

__all__ = ["CdpError", "CdpInputError", "__version__"]
__version__ = "0.1.0"
