"""Grounding from the outlines equals grounding from unified-planning's problem.

The compile grounds from the checked outlines (no unified-planning import on the
critical path); every other reader of a problem may too. This is the proof that the
two front ends give the same task: on every domain of the repository, of the test
data and of pddlgym's bundled corpus, on the cases where unified-planning's type
rules are special (``object`` declared in ``(:types ...)``), and on random typed
STRIPS domains with constants, negation, equality, repeated and negated ``:init``
facts, and ``object`` used or unused, declared or not.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.grounding.ground import ground_lifted, ground_problem
from cdp_symbolic.grounding.lifted import lift_outline, lift_up
from cdp_symbolic.pddl import read_pddl
from cdp_symbolic.pddl.reader import _up_parse

REPO = Path(__file__).resolve().parent.parent
FIELDS = (
    "name atoms actions init goal_pos goal_neg objects agents static_mask signatures"
    " type_parents".split()
)


def _pddlgym_pairs() -> list[tuple[Path, Path]]:
    spec = importlib.util.find_spec("pddlgym")
    assert spec is not None and spec.submodule_search_locations
    root = Path(next(iter(spec.submodule_search_locations))) / "pddl"
    pairs = []
    for name in ("blocks", "gripper", "depot", "hanoi", "easygripper", "manylogistics"):
        probs = sorted((root / name).glob("*.pddl"))
        pairs += [(root / f"{name}.pddl", p) for p in probs[:2]]
    return pairs


def _repo_pairs() -> list[tuple[Path, Path]]:
    out = []
    for dom in sorted(
        [*REPO.glob("domains/*/domain.pddl"), *REPO.glob("domains/*/*/domain.pddl")]
        + sorted(REPO.glob("tests/data/good/**/domain.pddl"))
    ):
        for prob in [dom.parent / "problem.pddl", *sorted(dom.parent.glob("problems/*.pddl"))]:
            if prob.is_file():
                out.append((dom, prob))
    return out


def assert_same_task(a, b) -> None:
    for f in FIELDS:
        assert getattr(a, f) == getattr(b, f), f


@pytest.mark.parametrize(
    "domain, problem",
    _repo_pairs() + _pddlgym_pairs(),
    ids=lambda p: str(p.relative_to(p.parents[1])) if isinstance(p, Path) else str(p),
)
def test_outline_grounding_equals_up_grounding(domain: Path, problem: Path) -> None:
    model = read_pddl(domain, problem)
    assert_same_task(ground_lifted(model.lifted()), ground_problem(model.problem))


TYPES_WITH_OBJECT = [
    "item - object object agent",
    "object agent item",
    "object item - object agent",
    "agent item - object object",
    "object agent - object item - object",
    "agent - object object item",
]
ACTIONS = {
    "untyped parameter": (
        "(seen ?x)",
        "(:action look :parameters (?a - agent ?x) :effect (seen ?x))",
    ),
    "item parameter": (
        "(seen ?x - item)",
        "(:action look :parameters (?a - agent ?x - item) :effect (seen ?x))",
    ),
}


@pytest.mark.parametrize("types", TYPES_WITH_OBJECT)
@pytest.mark.parametrize("action", sorted(ACTIONS))
def test_object_declared_in_types(tmp_path: Path, types: str, action: str) -> None:
    """``object`` in ``(:types ...)``: where unified-planning reads the files, the
    outline reads the same task (its type rules, in ``_Types``)."""
    pred, act = ACTIONS[action]
    (tmp_path / "domain.pddl").write_text(
        f"(define (domain d) (:requirements :strips :typing) (:types {types})"
        f" (:predicates {pred}) {act})"
    )
    (tmp_path / "problem.pddl").write_text(
        "(define (problem p) (:domain d) (:objects h - agent i1 - item)"
        " (:init) (:goal (and (seen i1))))"
    )
    try:
        model = read_pddl(tmp_path / "domain.pddl", tmp_path / "problem.pddl")
    except CdpInputError as err:
        assert "unified-planning could not read" in err.message  # the compile refuses it
        return
    assert_same_task(ground_lifted(model.lifted()), ground_problem(model.problem))


def test_the_corpus_is_not_empty() -> None:
    pairs = _repo_pairs()
    assert len(pairs) >= 8 and len(_pddlgym_pairs()) >= 10
    assert any("hide_and_seek" in str(d) for d, _ in pairs)


def test_parse_up_false_does_not_import_up(tmp_path: Path) -> None:
    import subprocess
    import sys

    code = (
        "import sys; from cdp_symbolic.pddl import load_domain;"
        "from cdp_symbolic.grounding import ground;"
        "m = load_domain('domains/kitchen', parse_up=False); t = ground(m);"
        "print(len(t.actions), 'unified_planning' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, check=True
    )
    n, imported = out.stdout.split()
    assert int(n) > 0 and imported == "False"


# -- random domains -------------------------------------------------------------------

NAMES = ["a", "b", "c", "d"]


@st.composite
def domains(draw: st.DrawFn) -> tuple[str, str]:
    """A random well-typed STRIPS domain and problem inside the supported fragment."""
    types = [f"t{i}" for i in range(draw(st.integers(1, 4)))]
    # a forest: a parent is an earlier type, ``object`` or none
    parents = {t: draw(st.sampled_from([None, "object", *types[:i]])) for i, t in enumerate(types)}
    use_object = draw(st.booleans())  # does anything use the type ``object``?
    kinds = types + (["object"] if use_object else [])

    def chain(t: str) -> list[str]:
        out = [t]
        while parents.get(out[-1]):
            out.append(parents[out[-1]])  # type: ignore[arg-type]
        return out

    def fits(t: str, want: str) -> bool:
        return want == "object" or want in chain(t)

    preds = {
        f"p{k}": [draw(st.sampled_from(kinds + ["agent"])) for _ in range(draw(st.integers(0, 2)))]
        for k in range(draw(st.integers(1, 4)))
    }
    consts = [(f"k{k}", draw(st.sampled_from(kinds))) for k in range(draw(st.integers(0, 2)))]
    objs = [("h", "agent"), ("r", "agent")] + [
        (f"o{k}", draw(st.sampled_from(types))) for k in range(draw(st.integers(1, 4)))
    ]

    def atom(pool: list[tuple[str, str]]) -> str | None:
        pred = draw(st.sampled_from(sorted(preds)))
        args = []
        for want in preds[pred]:
            ok = [n for n, t in pool if fits(t, want)]
            if not ok:
                return None
            args.append(draw(st.sampled_from(ok)))
        return f"({pred}{''.join(' ' + x for x in args)})"

    def lits(pool: list[tuple[str, str]], lo: int, hi: int, neg: bool = True) -> list[str]:
        out = []
        for _ in range(draw(st.integers(lo, hi))):
            lit = atom(pool)
            if lit is not None:
                out.append(f"(not {lit})" if neg and draw(st.booleans()) else lit)
        return out

    actions = []
    for k in range(draw(st.integers(1, 3))):
        params = [(f"?v{j}", draw(st.sampled_from(kinds))) for j in range(draw(st.integers(0, 3)))]
        if draw(st.booleans()):
            params.insert(draw(st.integers(0, len(params))), ("?ag", "agent"))
        pool = params + consts
        pre = lits(pool, 0, 3)
        if len(pool) >= 2 and draw(st.booleans()):
            eq = f"(= {pool[0][0]} {pool[1][0]})"
            pre.append(eq if draw(st.booleans()) else f"(not {eq})")
        eff = lits(pool, 1, 3)
        ps = " ".join(
            n if t == "object" and draw(st.booleans()) else f"{n} - {t}" for n, t in params
        )
        actions.append(
            f"(:action act{k} :parameters ({ps}) :precondition (and {' '.join(pre)})"
            f" :effect (and {' '.join(eff)}))"
        )
    # typed-list syntax: a name without "- parent" must not precede a "- parent" group
    with_parent = [f"{t} - {parents[t]}" for t in types if parents[t]]
    roots = [t for t in types if not parents[t]] + ["agent"]
    if draw(st.booleans()):  # ``object`` declared too: UP's reading has special cases
        roots.insert(draw(st.integers(0, len(roots))), "object")
    type_lines = " ".join(with_parent + roots)
    pred_lines = " ".join(
        f"({p}{''.join(f' ?a{i} - {t}' for i, t in enumerate(args))})" for p, args in preds.items()
    )
    const_lines = " ".join(f"{n} - {t}" for n, t in consts)
    domain = (
        "(define (domain rnd) (:requirements :strips :typing :negative-preconditions :equality)\n"
        f"(:types {type_lines})\n"
        + (f"(:constants {const_lines})\n" if consts else "")
        + f"(:predicates {pred_lines})\n"
        + "\n".join(actions)
        + ")"
    )
    every = consts + objs
    problem = (
        "(define (problem rp) (:domain rnd)\n"
        f"(:objects {' '.join(f'{n} - {t}' for n, t in objs)})\n"
        f"(:init {' '.join(lits(every, 0, 6) + lits(every, 0, 2, neg=False))})\n"
        f"(:goal (and {' '.join(lits(every, 0, 2))})))"
    )
    return domain, problem


@settings(max_examples=150, deadline=None)
@given(domains())
def test_random_domains_ground_the_same(tmp_path_factory, pair: tuple[str, str]) -> None:
    domain, problem = pair
    folder = tmp_path_factory.mktemp("rnd")
    (folder / "domain.pddl").write_text(domain)
    (folder / "problem.pddl").write_text(problem)
    try:
        model = read_pddl(folder / "domain.pddl", folder / "problem.pddl", parse_up=False)
    except CdpInputError:
        return  # our checks refuse it (e.g. an agent-typed predicate argument mix-up)
    try:
        up = _up_parse(domain, problem)
    except Exception:  # noqa: BLE001 - UP refuses what our checks let through: compile reports it
        return
    try:
        ref = ground_problem(up)
    except CdpInputError as err:
        with pytest.raises(CdpInputError) as mine:
            ground_lifted(lift_outline(model.domain_outline, model.problem_outline))
        assert mine.value.message == err.message
        return
    assert_same_task(ground_lifted(model.lifted()), ref)
    assert lift_up(up).init == model.lifted().init
