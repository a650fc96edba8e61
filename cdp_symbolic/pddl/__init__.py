"""Read PDDL domains and problems via unified-planning, with errors at ``path:line:col``.

``import cdp_symbolic.pddl`` is cheap: unified-planning is imported on first read.
"""

from cdp_symbolic.pddl.reader import PddlModel, load_domain, problem_files, read_pddl
from cdp_symbolic.pddl.source import Source

__all__ = ["PddlModel", "Source", "load_domain", "problem_files", "read_pddl"]
