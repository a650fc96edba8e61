"""Hide-and-seek world: map parsing, PDDL moves, views, hider policies, CDP maps."""

from __future__ import annotations

import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.grounding import ground
from cdp_symbolic.inference.divergence import DIVERGENCES, divergence
from cdp_symbolic.pddl import load_domain
from cdp_symbolic.scenarios.hide_seek import (
    Heading,
    Pose,
    build_world,
    cdp_map,
    cdp_set,
    choose_theta,
    compile_policies,
    compile_policy,
    ground_grid,
    load_strategy_spec,
    load_world,
    visibility_table,
    write_heatmap,
)
from cdp_symbolic.scenarios.hide_seek.cdp_map import heatmap_png, move_matrix
from cdp_symbolic.scenarios.hide_seek.grounded import grid_task, moves_from_state
from cdp_symbolic.scenarios.hide_seek.hider import (
    HiderState,
    advance,
    evasive_moves,
    hider_turn_distribution,
)
from cdp_symbolic.scenarios.hide_seek.mapfile import parse_map
from cdp_symbolic.scenarios.hide_seek.pddl_export import problem_pddl
from cdp_symbolic.scenarios.hide_seek.strategies import Evasion, Strategy
from cdp_symbolic.scenarios.hide_seek.visibility import line_of_sight, supercover

ROOT = Path(__file__).resolve().parent.parent
DOMAIN = ROOT / "domains/hide_and_seek/domain.pddl"
MAPS = ["small-dense-room", "medium-dense-room", "large-sparse-room", "crossroad"]


def grid_of(rows: str, decls: str = "") -> object:
    return parse_map(decls + "grid\n" + rows.strip() + "\n", "t/map.txt", default_name="t")


def world_of(grid):
    """An in-memory map's world, its moves grounded from the generated PDDL."""
    return build_world(grid, ground_grid(grid, DOMAIN))


@pytest.fixture(scope="module", params=MAPS)
def shipped(request: pytest.FixtureRequest):
    world = load_world(ROOT / "domains/hide_and_seek" / request.param)
    spec = load_strategy_spec(
        ROOT / f"htn_specs/hide_and_seek/{request.param}.yaml", world.grid, world.vis
    )
    return world, spec, compile_policies(list(spec.strategies), world)


# --- map parsing ---------------------------------------------------------------------


def test_parse_map_cells_objects_spots() -> None:
    g = grid_of(
        "B.#\n.1t\n...",
        "object B shelf tall\nobject t table low\nspot 1 nook\nstart hider c02_02\n",
    )
    assert (g.rows, g.cols, g.name) == (3, 3, "t")
    assert g.walls == {(0, 2)}
    assert [(o.name, o.tall, set(o.cells)) for o in g.objects] == [
        ("shelf", True, {(0, 0)}),
        ("table", False, {(1, 2)}),
    ]
    assert g.free == ((0, 1), (1, 0), (1, 1), (2, 0), (2, 1), (2, 2))
    assert g.spot_named("nook") == (1, 1) and g.parse_cell("nook") == (1, 1)
    assert g.parse_cell("c02_01") == (2, 1) and g.parse_cell("c00_00") is None
    assert dict(g.starts) == {"hider": (2, 2)}
    assert g.opaque == {(0, 2), (0, 0)} and g.blocked == {(0, 2), (0, 0), (1, 2)}
    assert g.cell_name((3, 12)) == "c03_12"


@pytest.mark.parametrize(
    ("text", "line", "col", "words"),
    [
        ("grid\n..\n.?\n", 3, 2, "undeclared symbol"),
        ("grid\n...\n..\n", 3, 2, "row has 2 cells"),
        ("grid\n.#.\n.#.\n", 2, 3, "cut off"),
        ("object B a tall\nobject B b tall\ngrid\nB.\n", 2, None, "declared twice"),
        ("object B a huge\ngrid\nB.\n", 1, None, "tall or low"),
        ("start hider c05_05\ngrid\n..\n", 1, None, "not a free cell"),
        ("frobnicate\ngrid\n..\n", 1, 1, "cannot read"),
        ("object B Shelf tall\ngrid\nB.\n", 1, 10, "bad object name"),
    ],
)
def test_parse_map_errors_have_locations(text: str, line: int, col: int | None, words: str) -> None:
    with pytest.raises(CdpInputError) as info:
        parse_map(text, "bad/map.txt")
    err = info.value
    assert (err.line, err.col) == (line, col) and words in err.message
    assert str(err).startswith(f"bad/map.txt:{line}")


# --- adjacency -----------------------------------------------------------------------


def brute_neighbours(g, cell):
    out = set()
    for r in range(g.rows):
        for c in range(g.cols):
            dr, dc = r - cell[0], c - cell[1]
            if max(abs(dr), abs(dc)) != 1 or not g.is_free((r, c)):
                continue
            if (
                dr
                and dc
                and (
                    not g.is_free((cell[0] + dr, cell[1])) or not g.is_free((cell[0], cell[1] + dc))
                )
            ):
                continue
            out.add((r, c))
    return out


def test_adjacency_matches_brute_force_and_pddl(shipped) -> None:
    world, _, _ = shipped
    g = world.grid
    facts = set()
    for cell in g.free:
        assert set(g.neighbours(cell)) == brute_neighbours(g, cell)
        for n in g.neighbours(cell):
            assert cell in g.neighbours(n)
            facts.add(f"(adjacent {g.cell_name(cell)} {g.cell_name(n)})")
    text = problem_pddl(g)
    assert set(_facts(text)) == facts and len(_facts(text)) == len(facts)
    assert problem_pddl(g) == text  # deterministic
    committed = ROOT / "domains/hide_and_seek" / g.name
    assert (committed / "problem.pddl").read_text() == text
    assert (committed / "domain.pddl").read_bytes() == (
        ROOT / "domains/hide_and_seek/domain.pddl"
    ).read_bytes()
    assert 7 <= g.rows <= 15 and 7 <= g.cols <= 15


def _facts(text: str) -> list[str]:
    return [f"(adjacent {a} {b})" for a, b in re.findall(r"\(adjacent (\S+) (\S+)\)", text)]


def test_moves_are_the_grounded_pddl_move_actions(shipped) -> None:
    world, _, _ = shipped
    gt, g = world.pddl, world.grid
    task = gt.task
    for agent, other in (("hider", "seeker"), ("seeker", "hider")):
        edges = set()
        for a in task.actions:
            if a.schema == "move" and a.agent == agent:
                edges.add((g.parse_cell(a.args[0]), g.parse_cell(a.args[1])))
        assert edges == {(c, n) for c in g.free for n in world.moves(c) if n != c}
        far = g.free[-1]
        for cell in g.free:
            if cell == far:
                continue
            state = gt.state(cell, far) if agent == "hider" else gt.state(far, cell)
            # every applicable ground action of the agent, and nothing else
            assert sorted(moves_from_state(gt, state, agent)) == sorted(world.moves(cell))
            assert gt.cell_of(state, agent) == cell and gt.cell_of(state, other) == far
    for (a, b), w in gt.weights.items():
        diagonal = a[0] != b[0] and a[1] != b[1]
        assert w == (math.sqrt(2) if diagonal else 1.0)
        assert world.dist[a][b] == pytest.approx(w)
    assert world.graph.number_of_edges() == len(gt.weights) // 2


def test_move_applies_the_ground_action_and_refuses_others() -> None:
    from cdp_symbolic.scenarios.hide_seek.grounded import IllegalMoveError

    world = world_of(grid_of("...\n.#."))
    gt = world.pddl
    state = gt.state((0, 0), (1, 2))
    after = gt.move(state, "hider", (0, 1))
    assert gt.cell_of(after, "hider") == (0, 1) and gt.cell_of(after, "seeker") == (1, 2)
    assert gt.task.state_atoms(after) >= {"(at hider c00_01)", "(at seeker c01_02)"}
    assert gt.move(after, "hider", (0, 1)) == after  # stay
    assert gt.step("hider", (0, 0), (0, 1)) == "(move c00_00 c00_01)"
    for bad in ((1, 1), (0, 2), (1, 2)):  # a wall; two cells away; not adjacent (corner)
        with pytest.raises(IllegalMoveError):
            gt.move(state, "hider", bad)


def test_stale_problem_is_refused() -> None:
    folder = ROOT / "domains/hide_and_seek/small-dense-room"
    task = ground(load_domain(folder))
    with pytest.raises(CdpInputError) as info:
        grid_task(task, grid_of("...\n..."), folder / "problem.pddl")
    assert "does not match map.txt" in info.value.message and info.value.hint


def test_no_corner_cutting() -> None:
    g = grid_of("..\n#.")
    assert set(g.neighbours((0, 0))) == {(0, 1)}
    world = world_of(g)
    assert world.moves((0, 0)) == ((0, 1), (0, 0))
    assert math.isclose(world.dist[(0, 0)][(1, 1)], 2.0)  # around the corner, not sqrt 2


# --- visibility ----------------------------------------------------------------------


def test_open_room_cone_facing_east() -> None:
    g = grid_of(".....\n.....\n.....\n.....\n.....")
    vis = visibility_table(g)
    expected = {(2, 2), (2, 3), (2, 4), (1, 3), (3, 3), (0, 4), (4, 4), (1, 4), (3, 4)}
    assert vis.visible((2, 2), Heading.E) == expected
    north_east = {(2, 2), (1, 2), (0, 2), (1, 3), (0, 3), (0, 4), (2, 3), (2, 4), (1, 4)}
    assert vis.visible((2, 2), Heading.NE) == north_east
    assert vis.visible((2, 2), Heading.W) == {(r, 4 - c) for r, c in expected}


def test_walls_and_tall_objects_block_low_objects_do_not() -> None:
    g = grid_of(".....\n.#...\n.....\n.t.T.\n.....", "object t rug low\nobject T lamp tall\n")
    vis = visibility_table(g)
    seen = vis.visible((1, 0), Heading.E)
    assert (1, 2) not in seen and (1, 3) not in seen and (1, 4) not in seen
    assert (0, 1) in seen and (2, 1) in seen
    seen = vis.visible((3, 0), Heading.E)
    assert (3, 2) in seen  # over the low rug
    assert (3, 4) not in seen  # behind the tall lamp


def test_diagonal_gap_between_corner_walls_is_closed() -> None:
    g = grid_of("...\n.#.\n#..", "")
    # (2,1)->(1,0): the ray runs through the corner shared by walls (1,1) and (2,0)
    assert not line_of_sight(g, (2, 1), (1, 0))
    g2 = grid_of("...\n.#.\n...", "")
    assert line_of_sight(g2, (2, 1), (1, 0))  # one wall only grazes the corner


def test_supercover_is_reversible() -> None:
    for a, b in [((0, 0), (3, 7)), ((5, 1), (0, 4)), ((2, 2), (6, 6)), ((1, 1), (1, 9))]:
        forward = [a] + [c for c, _ in supercover(a, b)]
        backward = [b] + [c for c, _ in supercover(b, a)]
        assert forward == backward[::-1]


def test_sight_symmetric_and_cones_cover_it(shipped) -> None:
    world, _, _ = shipped
    vis = world.vis
    for i, a in enumerate(vis.cells):
        union = 0
        for h in Heading:
            assert vis.sees(a, h, a)
            union |= vis.masks[i][h]
        assert union == vis.sight[i]
        for b in vis.cells:
            assert vis.in_sight(a, b) == vis.in_sight(b, a)


# --- strategies and policies ---------------------------------------------------------


def _walk_support(policy, start):
    """All cells reachable under the support; asserts there is no cycle."""
    order, state, stack = [], {}, [start]
    while stack:
        cell = stack[-1]
        if cell not in state:
            state[cell] = "open"
            for n in policy.moves[cell]:
                if n == cell:
                    continue
                assert state.get(n) != "open", f"{policy.name}: cycle through {n}"
                if n not in state:
                    stack.append(n)
        else:
            stack.pop()
            if state[cell] == "open":
                state[cell] = "done"
                order.append(cell)
    return order


def test_policy_reaches_hiding_place_from_every_cell(shipped) -> None:
    world, spec, policies = shipped
    assert 6 <= len(policies) <= 8
    assert len({p.hide_cell for p in policies}) == len(policies)
    for policy in policies:
        assert policy.moves[policy.hide_cell] == (policy.hide_cell,)
        for cell in world.grid.free:
            dist = policy.distribution(cell)
            assert math.isclose(sum(dist.values()), 1.0)
            assert set(dist) <= set(world.moves(cell))
            if cell != policy.hide_cell:
                assert cell not in dist
        for cell in world.grid.free:
            sinks = [c for c in _walk_support(policy, cell) if policy.moves[c] == (c,)]
            assert sinks == [policy.hide_cell]


def test_route_visits_waypoints_in_order(shipped) -> None:
    world, _, policies = shipped
    for policy in policies:
        targets, paths = policy.targets, [[policy.targets[0]]]
        while paths:
            path = paths.pop()
            nxt = policy.moves[path[-1]]
            if nxt == (path[-1],):
                seen = [c for c in path if c in targets]
                assert [t for t in targets if t in seen] == list(targets)
                assert seen.index(targets[-1]) == len(seen) - 1
                continue
            paths += [path + [n] for n in nxt]


def test_tied_moves_share_probability() -> None:
    g = grid_of("...\n...")
    world = world_of(g)
    near = compile_policy(Strategy("near", (), (1, 2)), world)
    assert near.distribution((0, 0)) == {(0, 1): 0.5, (1, 1): 0.5}
    via = compile_policy(Strategy("via", ((0, 2),), (1, 2)), world)
    assert via.moves[(0, 2)] == ((1, 2),)
    assert via.distribution((0, 0)) == {(0, 1): 1.0}  # joins the route at its start
    assert via.phase[(0, 2)] == 1 and via.phase[(0, 0)] == -1


def test_evasion_leaves_the_seekers_view_then_resumes() -> None:
    g = grid_of(".......\n.......\n...#...\n.......")
    world = world_of(g)
    policy = compile_policy(Strategy("east", (), (1, 6)), world)
    seeker = Pose((1, 5), Heading.W)
    state = HiderState(Pose((1, 2), Heading.E))
    seen, dist = hider_turn_distribution(policy, world, Evasion(2), state, seeker)
    assert seen.evade_left == 2 and seen.threat == seeker
    assert dist == evasive_moves(world, (1, 2), seeker)
    for cell in dist:
        assert not world.sees(seeker, cell)
        assert world.dist[(1, 5)][cell] >= world.dist[(1, 5)][(1, 2)]
    after = advance(advance(seen, next(iter(dist))), (3, 0))
    assert after.evade_left == 0 and after.threat is None
    unseen = HiderState(Pose((1, 2), Heading.W))
    _, dist = hider_turn_distribution(policy, world, Evasion(2), unseen, seeker)
    assert dist == policy.distribution((1, 2))


def _spec(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "s.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("text", "line", "words"),
    [
        ("strategies:\n  - name: a\n    hide_at: nowhere\n", 3, "no free cell"),
        ("strategies:\n  - name: a\n    hide_at: c01_01\n    wayponts: []\n", 4, "unknown key"),
        (
            "strategies:\n  - name: a\n    hide_at: sofa\n  - name: a\n    hide_at: c01_01\n",
            4,
            "defined twice",
        ),
        (
            "strategies:\n  - name: a\n    waypoints: [c01_01, c09_09]\n    hide_at: c01_01\n",
            3,
            "no free cell",
        ),
        ("evasion: {steps: 0}\nstrategies:\n  - {name: a, hide_at: c01_01}\n", 1, "evasion"),
        ("strategies: [\n", 2, "not valid YAML"),
        ("cdp: {divergence: kl}\nstrategies:\n  - {name: a, hide_at: c01_01}\n", 1, "divergence"),
        ("cdp:\n  theta: 3\nstrategies:\n  - {name: a, hide_at: c01_01}\n", 2, "below 4"),
        ("cdp:\n  tehta: 5\nstrategies:\n  - {name: a, hide_at: c01_01}\n", 2, "unknown key"),
    ],
)
def test_strategy_spec_errors(tmp_path: Path, text: str, line: int, words: str) -> None:
    g = grid_of("S..\n...\n...", "object S sofa tall\n")
    with pytest.raises(CdpInputError) as info:
        load_strategy_spec(_spec(tmp_path, text), g, visibility_table(g))
    assert info.value.line == line and words in info.value.message


def test_object_reference_is_least_visible_side(tmp_path: Path) -> None:
    g = grid_of("....\n.S..\n....\n..#.", "object S sofa tall\n")
    vis = visibility_table(g)
    spec = load_strategy_spec(
        _spec(tmp_path, "strategies:\n  - {name: a, hide_at: sofa}\n"), g, vis
    )
    cell = spec.strategies[0].hide_at
    sides = [c for c in g.free if max(abs(c[0] - 1), abs(c[1] - 1)) == 1]
    assert cell in sides and vis.score(cell) == min(vis.score(c) for c in sides)
    assert spec.evasion == Evasion(2) and spec.theta == 4.0 and spec.divergence == "disjoint"


# --- CDP map -------------------------------------------------------------------------


def test_cdp_map_corridor_known_values() -> None:
    world = world_of(parse_map("grid\n.....\n", "c.txt"))
    bank = [
        compile_policy(Strategy(n, (), h), world)
        for n, h in (("west", (0, 0)), ("east", (0, 4)), ("three", (0, 3)))
    ]
    m = cdp_map(world, bank, "disjoint")
    assert [m[(0, c)] for c in range(5)] == [2, 2, 2, 3, 2]
    assert cdp_map(world, bank, "count") == m  # deterministic moves: both count forms agree
    assert cdp_map(world, bank, "tv") == m  # and TV is the count
    assert cdp_set(m, 2) == {(0, 3)}


def test_cdp_map_ties_disjoint_vs_count_vs_tv() -> None:
    world = world_of(parse_map("grid\n...\n...\n", "c.txt"))
    bank = [
        compile_policy(Strategy("low", (), (1, 2)), world),
        compile_policy(Strategy("high", (), (0, 2)), world),
    ]
    # at (0,0) "low" may step E or SE, "high" only E
    assert cdp_map(world, bank, "disjoint")[(0, 0)] == 0.0  # both may step east
    assert cdp_map(world, bank, "count")[(0, 0)] == 1.0  # the supports differ
    assert cdp_map(world, bank, "tv")[(0, 0)] == pytest.approx(0.5)


@pytest.fixture(scope="module")
def small_bank():
    world = load_world(ROOT / "domains/hide_and_seek/small-dense-room")
    spec = load_strategy_spec(
        ROOT / "htn_specs/hide_and_seek/small-dense-room.yaml", world.grid, world.vis
    )
    return world, compile_policies(list(spec.strategies), world)


@pytest.mark.parametrize("name", sorted(DIVERGENCES))
def test_cdp_map_is_the_pair_sum_of_every_core_divergence(small_bank, name: str) -> None:
    world, bank = small_bank
    m = cdp_map(world, bank, name)
    for cell in world.grid.free[::5]:
        rows = move_matrix(world, bank, cell)
        assert rows.sum(axis=1) == pytest.approx(1.0)
        want = sum(
            divergence(name, rows[i], rows[j])
            for i in range(len(bank))
            for j in range(i + 1, len(bank))
        )
        assert m[cell] == pytest.approx(want, abs=1e-9)
    with pytest.raises(CdpInputError):
        cdp_map(world, bank, "nope")


def test_shipped_theta_follows_the_documented_rule(shipped) -> None:
    world, spec, policies = shipped
    assert spec.divergence == "disjoint"
    m = cdp_map(world, policies, spec.divergence)
    n = len(world.grid.free)
    theta = spec.theta
    assert theta >= 4 and len(cdp_set(m, theta)) <= 0.2 * n
    assert theta == 4 or len(cdp_set(m, theta - 1)) > 0.2 * n
    assert cdp_set(m, theta)
    assert choose_theta(m, "disjoint") == theta
    tv = cdp_map(world, policies, "tv")
    assert len(cdp_set(tv, choose_theta(tv, "tv"))) <= 0.2 * n


def test_write_heatmap(tmp_path: Path) -> None:
    g = grid_of("S..\n...", "object S sofa tall\n")
    values = {c: float(i) for i, c in enumerate(g.free)}
    out = write_heatmap(g, values, tmp_path / "h.png", theta=2)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert list(tmp_path.iterdir()) == [out]
    assert heatmap_png(g, values, 2) == out.read_bytes()  # same input, same bytes


# --- PDDL ----------------------------------------------------------------------------


def test_generator_check_mode_is_clean() -> None:
    maps = [str(ROOT / "domains/hide_and_seek" / m / "map.txt") for m in MAPS]
    done = subprocess.run(
        [sys.executable, str(ROOT / "tools/make_grid_pddl.py"), "--check", *maps],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr


def test_unified_planning_reads_each_map(shipped) -> None:
    task = shipped[0].pddl.task  # read by unified-planning, grounded by the core
    assert {s.name for s in task.signatures} == {"move", "stay"}
    for sig in task.signatures:
        assert sig.types.count("agent") == 1 and sig.agent_pos == len(sig.types) - 1
    assert set(task.agents) == {"hider", "seeker"}


def test_pddlgym_reads_the_small_map(tmp_path: Path) -> None:
    sys.modules.setdefault("gym_notices", None)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        from pddlgym.core import PDDLEnv

    folder = ROOT / "domains/hide_and_seek/small-dense-room"
    shutil.copy(folder / "problem.pddl", tmp_path / "problem.pddl")
    env = PDDLEnv(
        str(folder / "domain.pddl"),
        str(tmp_path),
        operators_as_actions=True,
        dynamic_action_space=True,
    )
    obs, _ = env.reset()
    acts = {str(a) for a in env.action_space.all_ground_literals(obs)}
    assert "stay(c03_04:cell,hider:agent)" in acts
    assert "move(c07_07:cell,c06_07:cell,seeker:agent)" in acts


def test_a_billion_laughs_strategy_spec_is_refused_at_once(tmp_path: Path) -> None:
    import time

    rows = ["a: &a [x, x, x, x, x, x, x, x, x, x]"]
    for prev, name in zip("abcdef", "bcdefg", strict=True):
        rows.append(f"{name}: &{name} [" + ", ".join([f"*{prev}"] * 10) + "]")
    spec = tmp_path / "bomb.yaml"
    spec.write_text("\n".join(rows) + "\n")
    grid = load_world(ROOT / "domains/hide_and_seek/small-dense-room").grid
    t0 = time.perf_counter()
    with pytest.raises(CdpInputError, match="expands the file past"):
        load_strategy_spec(spec, grid)
    assert time.perf_counter() - t0 < 5
