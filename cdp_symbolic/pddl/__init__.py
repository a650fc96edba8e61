"""Read PDDL domains and problems, with errors at ``path:line:col``.

Our own checks and outlines come first (the grounder reads the outlines); then
unified-planning parses the files as a second reader and safety net, at once or,
with ``parse_up=False``, on first use of ``PddlModel.problem``. ``import
cdp_symbolic.pddl`` is cheap: unified-planning is imported on first parse.
"""

from cdp_symbolic.pddl.reader import PddlModel, load_domain, problem_files, read_pddl
from cdp_symbolic.pddl.source import Source

__all__ = ["PddlModel", "Source", "load_domain", "problem_files", "read_pddl"]
