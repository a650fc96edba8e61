"""Read a domain folder into a unified-planning problem, with errors that point into the files.

The pipeline, one stage a line: decode the bytes, parse the s-expressions (balanced
parentheses), lift the sections, refuse constructs outside the fragment, check names
and arities, then hand the text to unified-planning's ``PDDLReader`` and re-check its
problem kind. Every stage raises :class:`~cdp_symbolic.errors.CdpInputError` with a
location; unified-planning is imported only when a file is actually read.

unified-planning's grammar reads about 30 kB of PDDL a second, so a file larger than
:data:`MAX_PDDL_BYTES` is refused before anything is parsed, and a parse that runs
longer than two seconds is announced on the progress logger (which file, how large).
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path
from typing import Any

from cdp_symbolic.errors import CdpInputError, UnsupportedError, suggest
from cdp_symbolic.pddl.checks import check_agents, check_domain, check_problem
from cdp_symbolic.pddl.fragment import check_domain_fragment, check_problem_fragment
from cdp_symbolic.pddl.outline import (
    DomainOutline,
    ProblemOutline,
    outline_domain,
    outline_problem,
)
from cdp_symbolic.pddl.progress import heartbeat, size_text
from cdp_symbolic.pddl.sexpr import blank_comments, parse_sexpr
from cdp_symbolic.pddl.source import MAX_PDDL_BYTES, Source

DOMAIN_FILE = "domain.pddl"
PROBLEM_FILE = "problem.pddl"
PROBLEMS_DIR = "problems"


class PddlModel:
    """A domain and one of its problems: the source text, the checked outlines, and the
    unified-planning problem.

    The outlines are enough to ground (:func:`~cdp_symbolic.grounding.lifted.lift_outline`).
    ``problem`` is unified-planning's reading: parsed by :func:`read_pddl` unless it was
    asked not to (``parse_up=False``), else on first use.
    """

    __slots__ = (
        "domain_path",
        "problem_path",
        "domain_text",
        "problem_text",
        "domain_outline",
        "problem_outline",
        "_problem",
    )

    def __init__(
        self,
        domain: Source,
        problem: Source,
        domain_outline: DomainOutline,
        problem_outline: ProblemOutline,
    ) -> None:
        self.domain_path: Path = domain.path
        self.problem_path: Path = problem.path
        self.domain_text: str = domain.text
        self.problem_text: str = problem.text
        self.domain_outline = domain_outline
        self.problem_outline = problem_outline
        self._problem: Any = None

    @property
    def problem(self) -> Any:
        """The unified-planning ``Problem`` (imports and parses on first use)."""
        if self._problem is None:
            # the texts read, not the files again: they may have changed since
            self._problem = _up_checked(
                Source(self.domain_text, self.domain_path),
                Source(self.problem_text, self.problem_path),
            )
        return self._problem

    def lifted(self) -> Any:
        """What the grounder reads (:class:`~cdp_symbolic.grounding.lifted.Lifted`),
        straight from the outlines."""
        from cdp_symbolic.grounding.lifted import lift_outline

        return lift_outline(self.domain_outline, self.problem_outline)


def problem_files(domain_dir: Path | str) -> list[Path]:
    """``domain_dir/problem.pddl`` and the sorted ``domain_dir/problems/*.pddl``.

    Raises CdpInputError naming the folder if it, its ``domain.pddl`` or every
    problem file is missing.
    """
    folder = Path(domain_dir)
    if not folder.is_dir():
        raise CdpInputError(
            "domain folder not found",
            folder,
            hint="expected a folder holding domain.pddl and problem.pddl",
        )
    if not (folder / DOMAIN_FILE).is_file():
        raise CdpInputError(f"no {DOMAIN_FILE} in the domain folder", folder)
    found = [folder / PROBLEM_FILE] if (folder / PROBLEM_FILE).is_file() else []
    if (folder / PROBLEMS_DIR).is_dir():
        found += sorted(p for p in (folder / PROBLEMS_DIR).glob("*.pddl") if p.is_file())
    if not found:
        raise CdpInputError(
            f"no problem file in the domain folder (looked for {PROBLEM_FILE}"
            f" and {PROBLEMS_DIR}/*.pddl)",
            folder,
        )
    return found


def load_domain(
    domain_dir: Path | str,
    problem: str | None = None,
    *,
    max_bytes: int = MAX_PDDL_BYTES,
    parse_up: bool = True,
) -> PddlModel:
    """Read ``domain_dir/domain.pddl`` with the problem named ``problem`` (file name or
    stem among :func:`problem_files`; default: the first); see :func:`read_pddl`.

    A domain folder is what the commands run, so every action must have exactly one
    agent parameter (:func:`~cdp_symbolic.pddl.checks.check_agents`)."""
    folder = Path(domain_dir)
    files = problem_files(folder)
    chosen = files[0]
    if problem is not None:
        matches = [p for p in files if problem in (p.name, p.stem)]
        if not matches:
            names = [p.stem for p in files]
            hint = suggest(problem, names) or f"available: {', '.join(names)}"
            raise CdpInputError(
                f"no problem named '{problem}' in the domain folder", folder, hint=hint
            )
        chosen = matches[0]
    return read_pddl(
        folder / DOMAIN_FILE, chosen, max_bytes=max_bytes, parse_up=parse_up, agents=True
    )


def read_pddl(
    domain_path: Path | str,
    problem_path: Path | str,
    *,
    max_bytes: int = MAX_PDDL_BYTES,
    parse_up: bool = True,
    agents: bool = False,
) -> PddlModel:
    """Check and parse one domain file and one problem file (see the module docstring).

    Either file larger than ``max_bytes`` is refused (CdpInputError) unread.
    ``agents=True`` also requires exactly one agent parameter per action (plain PDDL,
    such as pddlgym's domains, has none).
    ``parse_up=False`` stops after the checks: unified-planning then reads the texts
    on first use of ``problem`` (or another process calls :func:`read_sources`).
    """
    domain_path, problem_path = Path(domain_path), Path(problem_path)
    dom_src = Source.read(domain_path, max_bytes)
    domain = _read_domain(dom_src, agents)  # before the problem is read: its errors first
    return _read_problem(dom_src, domain, Source.read(problem_path, max_bytes), parse_up)


def read_sources(domain: Source, problem: Source) -> PddlModel:
    """:func:`read_pddl` on texts already read (another process's copy of the files:
    the compile's unified-planning worker reads exactly what the compile read)."""
    return _read_problem(domain, _read_domain(domain), problem, parse_up=True)


def _read_domain(src: Source, agents: bool = False) -> DomainOutline:
    outline = outline_domain(parse_sexpr(src), src)
    check_domain_fragment(outline, src)
    check_domain(outline, src)
    if agents:
        check_agents(outline, src)
    return outline


def _read_problem(
    dom_src: Source, domain: DomainOutline, prob_src: Source, parse_up: bool
) -> PddlModel:
    problem = outline_problem(parse_sexpr(prob_src), prob_src)
    check_problem_fragment(problem, prob_src)
    check_problem(problem, domain, prob_src)
    model = PddlModel(dom_src, prob_src, domain, problem)
    if parse_up:
        model._problem = _up_checked(dom_src, prob_src)
    return model


def _up_checked(dom_src: Source, prob_src: Source) -> Any:
    """unified-planning's ``Problem`` for two checked texts, its problem kind checked
    too; errors point into the files."""
    size = size_text(len(prob_src.text.encode("utf-8")))
    with heartbeat(f"parsing {_shown(prob_src.path)} ({size}) with unified-planning"):
        up_problem = _parse_with_up(dom_src, prob_src)
    check_kind(up_problem, dom_src)
    return up_problem


def _shown(path: Path) -> str:
    """``problems/p1.pddl``: the file with its folder, enough to tell problems apart."""
    return str(Path(path.parent.name, path.name)) if path.parent.name else path.name


def _up_parse(domain_text: str, problem_text: str | None) -> Any:
    """Parse with UP's ``PDDLReader`` on its default environment, banner silenced.

    A private ``Environment()`` would be cleaner, but UP 1.3's grounder (hence its
    ``SequentialSimulator``) builds actions in the global environment and then fails
    on problems from any other one. ``error_used_name`` is lifted while parsing only:
    pddlgym-style domains name a predicate after each action (``stack``), which UP
    otherwise refuses; the warning it issues instead is silenced. Comments are blanked
    first (:func:`~cdp_symbolic.pddl.sexpr.blank_comments`): both readers then read
    the same tokens.
    """
    from unified_planning.environment import get_environment
    from unified_planning.io import PDDLReader

    env = get_environment()
    env.credits_stream = None
    strict = env.error_used_name
    env.error_used_name = False
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return PDDLReader(env).parse_problem_string(
                blank_comments(domain_text),
                None if problem_text is None else blank_comments(problem_text),
            )
    finally:
        env.error_used_name = strict


def _parse_with_up(domain: Source, problem: Source) -> Any:
    try:
        return _up_parse(domain.text, problem.text)
    except Exception as err:  # UP raises SyntaxError, KeyError, AssertionError, pyparsing...
        raise _located(err, domain, problem) from err


_LINE_COL = re.compile(r"line:? (\d+), col:? (\d+)")


def _located(err: Exception, domain: Source, problem: Source) -> CdpInputError:
    """Map an error unified-planning raised to the file (and place) it came from."""
    from pyparsing import ParseBaseException

    # UP's messages do not say which file. It runs the grammar on both files before
    # building anything, so a grammar error is the domain's only if the domain alone
    # fails the grammar too; any other error is the domain's if the domain alone fails.
    src = problem
    try:
        _up_parse(domain.text, None)
    except ParseBaseException:
        src = domain
    except Exception:
        if not isinstance(err, ParseBaseException):
            src = domain
    message = str(getattr(err, "msg", None) or err).strip().splitlines()
    first = message[0] if message else type(err).__name__
    first = _LINE_COL.sub("", first).rstrip(" .,:").removesuffix(" found at").strip()
    text = f"unified-planning could not read this file: {first}"
    loc = getattr(err, "loc", None)
    if isinstance(loc, int):  # pyparsing: an offset; tabs/case changes keep offsets
        return src.error(text, loc)
    match = _LINE_COL.search(str(err))
    return CdpInputError(text, src.path, *((int(match[1]), int(match[2])) if match else ()))


# unified-planning's problem-kind features that the bitmask task can represent. UP 1.3
# never turns unit costs into PLAN_LENGTH (it compares an FNode with 1), so the cost
# features are allowed: the fragment check has already made every cost the constant 1.
SUPPORTED_FEATURES = frozenset(
    "ACTION_BASED FLAT_TYPING HIERARCHICAL_TYPING NEGATIVE_CONDITIONS EQUALITIES"
    " PLAN_LENGTH ACTIONS_COST INT_NUMBERS_IN_ACTIONS_COST".split()
)


def check_kind(problem: Any, domain: Source) -> None:
    """Safety net after parsing: refuse any problem-kind feature the checks above missed."""
    extra = sorted(set(problem.kind.features) - SUPPORTED_FEATURES)
    if not extra:
        return
    what = extra[0].lower().replace("_", " ")
    text = blank_comments(domain.text).lower()
    match = re.search(r"\(\s*(increase|when|forall|exists|or|imply)\b", text)
    raise domain.error(
        f"unified-planning classifies this problem as using {what} ({', '.join(extra)}),"
        " which is outside the supported STRIPS fragment",
        match.start() if match else None,
        hint="action costs need '(:metric minimize (total-cost))' in the problem"
        if any("NUMERIC" in f or "FLUENTS" in f for f in extra)
        else None,
        kind=UnsupportedError,
    )
