"""Hider strategies (Sec. 5, "Policy Bank"): load the YAML spec, compile grid policies.

A strategy is a chain of waypoints ending at a hiding place. A *reference* names a cell:
a cell name (``c03_04``), a spot declared in ``map.txt``, or an object, which stands for
the free cell 8-adjacent to it with the lowest visibility score (its most hidden side;
ties go to the first cell in row-major order).

Compiled, the route is the union of all tied shortest paths through the targets. The
policy is Markov in the hider's cell, so the seeker's Bayes update needs no hidden
"progress": on the route the hider takes any shortest-path move toward the target of
its leg (a cell on several legs belongs to the one nearest the end, so the cost-to-go
strictly falls and the route never loops); off the route it joins the route at the
nearest route cell. Tied moves share the probability equally. At the hiding place it
stays. The evasive manoeuvre (``Evasion``) is layered on top in ``hider.py``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import networkx as nx
import numpy as np
import yaml

from cdp_symbolic.errors import CdpInputError, suggest
from cdp_symbolic.htn.yamlread import MAX_SPEC_BYTES, compose
from cdp_symbolic.inference.divergence import COUNT_THETA, DIVERGENCES
from cdp_symbolic.scenarios.hide_seek.grid import Cell, GridMap
from cdp_symbolic.scenarios.hide_seek.visibility import VisibilityTable, visibility_table
from cdp_symbolic.scenarios.hide_seek.world import TIE_EPS, World
from cdp_symbolic.textfile import read_text

_TOP_KEYS = ("strategies", "evasion", "cdp")
DEFAULT_EVASION_STEPS = 2
DEFAULT_THETA = COUNT_THETA  # paper: theta >= 4 with the count divergence
#: The count form for tied (set-valued) moves: a pair counts when it shares no move.
DEFAULT_DIVERGENCE = "disjoint"


@dataclass(frozen=True, slots=True)
class Strategy:
    """One hider strategy: resolved waypoint cells and hiding cell (``refs`` as written)."""

    name: str
    waypoints: tuple[Cell, ...]
    hide_at: Cell
    refs: tuple[str, ...] = field(default=(), compare=False)


@dataclass(frozen=True, slots=True)
class Evasion:
    """The fixed evasive manoeuvre: ``steps`` moves away once the hider sees the seeker."""

    steps: int = DEFAULT_EVASION_STEPS


@dataclass(frozen=True, slots=True)
class StrategySpec:
    """A whole spec file; ``theta`` is the CDP threshold chosen for the map (Eq. 9),
    for the ``divergence`` named in the spec (a key of the core ``DIVERGENCES``)."""

    strategies: tuple[Strategy, ...]
    evasion: Evasion
    theta: float = DEFAULT_THETA
    source: str | None = None
    divergence: str = DEFAULT_DIVERGENCE


@dataclass(frozen=True, slots=True, eq=False)
class HiderPolicy:
    """A strategy compiled to next-move sets: ``moves[cell]`` is uniform over its cells.

    ``phase[cell]`` is the index in ``targets`` a route cell heads for (the hiding cell
    itself: the last index), -1 where the hider is still joining the route.
    """

    name: str
    hide_cell: Cell
    targets: tuple[Cell, ...]
    route: frozenset[Cell]
    phase: dict[Cell, int]
    moves: dict[Cell, tuple[Cell, ...]]

    def distribution(self, cell: Cell) -> dict[Cell, float]:
        """pi_g(. | cell) when the hider does not see the seeker."""
        nxt = self.moves[cell]
        return {n: 1.0 / len(nxt) for n in nxt}

    def probability(self, cell: Cell, nxt: Cell) -> float:
        moves = self.moves.get(cell, ())
        return 1.0 / len(moves) if nxt in moves else 0.0


def resolve(ref: str, grid: GridMap, vis: VisibilityTable) -> Cell | None:
    """The cell a reference names, or None."""
    cell = grid.parse_cell(ref)
    if cell is not None:
        return cell
    obj = grid.object_named(ref)
    if obj is None:
        return None
    around = {(r + dr, c + dc) for r, c in obj.cells for dr in (-1, 0, 1) for dc in (-1, 0, 1)}
    sides = [c for c in grid.free if c in around]
    return min(sides, key=vis.score) if sides else None


def load_strategy_spec(
    path: Path | str, grid: GridMap, vis: VisibilityTable | None = None
) -> StrategySpec:
    """Read and check a strategy YAML; every error names ``path:line:col``.

    ``vis`` (default: ``visibility_table(grid)``) resolves object references.
    """
    try:
        # a regular file, at most MAX_SPEC_BYTES, UTF-8 (a pipe or /dev/zero is refused)
        text = read_text(path, limit=MAX_SPEC_BYTES, what="strategy file")
        # the bounded composer first: it refuses alias bombs and deep nesting, after
        # which safe_load's expansion is bounded too
        try:
            root = compose(text, Path(path))
        except CdpInputError as err:  # keep this loader's wording for syntax errors
            if not err.message.startswith("YAML syntax error: "):
                raise
            raise CdpInputError(
                "not valid YAML: " + err.message.removeprefix("YAML syntax error: "),
                path=err.path,
                line=err.line,
                col=err.col,
            ) from err
        data = yaml.safe_load(text)
    except OSError as err:
        raise CdpInputError(f"cannot read strategies: {err.strerror}", path=path) from err
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        raise CdpInputError(
            f"not valid YAML: {getattr(err, 'problem', err)}",
            path=path,
            line=mark.line + 1 if mark else None,
            col=mark.column + 1 if mark else None,
        ) from err

    def fail(msg: str, *keys: str | int, hint: str | None = None) -> CdpInputError:
        line, col = _locate(root, keys)
        return CdpInputError(
            msg, path=path, line=line, col=col, hint=hint, trail=tuple(str(k) for k in keys)
        )

    vis = vis or visibility_table(grid)
    if not isinstance(data, dict):
        raise fail("the top level must be a mapping with 'strategies' (and 'evasion')")
    for key in data:
        if key not in _TOP_KEYS:
            raise fail(f"unknown key {key!r}", key, hint=suggest(str(key), _TOP_KEYS))
    items = data.get("strategies")
    if not isinstance(items, list) or not items:
        raise fail("'strategies' must be a non-empty list", "strategies")
    out: list[Strategy] = []
    for i, item in enumerate(items):
        if not isinstance(item, dict) or not isinstance(item.get("name"), str):
            raise fail("a strategy needs a 'name' string", "strategies", i)
        for key in item:
            if key not in ("name", "waypoints", "hide_at", "note"):
                raise fail(
                    f"unknown key {key!r}",
                    "strategies",
                    i,
                    key,
                    hint=suggest(str(key), ["name", "waypoints", "hide_at", "note"]),
                )
        if item["name"] in {s.name for s in out}:
            raise fail(f"strategy {item['name']!r} defined twice", "strategies", i, "name")
        refs = item.get("waypoints") or []
        if not isinstance(refs, list) or not all(isinstance(r, str) for r in refs):
            raise fail("'waypoints' must be a list of names", "strategies", i, "waypoints")
        if not isinstance(item.get("hide_at"), str):
            raise fail("'hide_at' must name a cell, spot or object", "strategies", i)
        cells = []
        for j, ref in enumerate([*refs, item["hide_at"]]):
            cell = resolve(ref, grid, vis)
            if cell is None:
                where = ("waypoints", j) if j < len(refs) else ("hide_at",)
                raise fail(
                    f"{ref!r} is no free cell, spot or object of map {grid.name}",
                    "strategies",
                    i,
                    *where,
                    hint=suggest(ref, grid.names()),
                )
            cells.append(cell)
        out.append(Strategy(item["name"], tuple(cells[:-1]), cells[-1], (*refs, item["hide_at"])))
    ev = data.get("evasion", {}) or {}
    steps = ev.get("steps", DEFAULT_EVASION_STEPS) if isinstance(ev, dict) else None
    if not isinstance(steps, int) or isinstance(steps, bool) or steps < 1:
        raise fail("'evasion' must be a mapping with an integer 'steps' >= 1", "evasion")
    cdp = data.get("cdp", {}) or {}
    if not isinstance(cdp, dict):
        raise fail("'cdp' must be a mapping with 'theta' (and 'divergence')", "cdp")
    for key in cdp:
        if key not in ("theta", "divergence"):
            raise fail(
                f"unknown key {key!r}", "cdp", key, hint=suggest(str(key), ["theta", "divergence"])
            )
    divergence = cdp.get("divergence", DEFAULT_DIVERGENCE)
    if divergence not in DIVERGENCES:
        raise fail(
            f"unknown divergence {divergence!r}",
            "cdp",
            "divergence",
            hint="choose one of " + ", ".join(DIVERGENCES),
        )
    theta = cdp.get("theta", DEFAULT_THETA)
    if not isinstance(theta, int | float) or isinstance(theta, bool):
        raise fail("'theta' must be a number", "cdp", "theta")
    if DIVERGENCES[divergence].count_form and theta < COUNT_THETA:
        raise fail(
            f"theta {theta} is below 4, the paper's least for the count divergence", "cdp", "theta"
        )
    return StrategySpec(tuple(out), Evasion(steps), float(theta), str(path), divergence)


def load_strategies(
    path: Path | str, grid: GridMap, vis: VisibilityTable | None = None
) -> list[Strategy]:
    """The strategies of a spec file (see ``load_strategy_spec`` for the evasion too)."""
    return list(load_strategy_spec(path, grid, vis).strategies)


def _locate(node: Any, keys: tuple[str | int, ...]) -> tuple[int | None, int | None]:
    """1-based line/col of the deepest node reachable along ``keys``."""
    best = node
    for key in keys:
        if isinstance(node, yaml.MappingNode):
            node = next((v for k, v in node.value if k.value == str(key)), None)
        elif isinstance(node, yaml.SequenceNode) and isinstance(key, int) and key < len(node.value):
            node = node.value[key]
        else:
            node = None
        if node is None:
            break
        best = node
    if best is None:
        return None, None
    return best.start_mark.line + 1, best.start_mark.column + 1


def compile_policy(strategy: Strategy, world: World) -> HiderPolicy:
    """The grid policy of one strategy (see the module docstring for the rules)."""
    dist = world.dist
    targets: list[Cell] = []
    for cell in (*strategy.waypoints, strategy.hide_at):
        if not targets or targets[-1] != cell:
            targets.append(cell)
    k = len(targets)
    togo = [0.0] * k  # route length from target i to the end
    for i in range(k - 2, -1, -1):
        togo[i] = togo[i + 1] + dist[targets[i]][targets[i + 1]]
    value: dict[Cell, float] = {targets[-1]: 0.0}
    phase: dict[Cell, int] = {targets[-1]: k - 1}
    for i in range(1, k):
        a, b = targets[i - 1], targets[i]
        for c in world.grid.free:
            if abs(dist[a][c] + dist[c][b] - dist[a][b]) > TIE_EPS:
                continue
            # a later leg never has a larger cost-to-go (triangle inequality), so a
            # cell on several legs belongs to the last: moves strictly lower the value
            value[c], phase[c] = dist[c][b] + togo[i], i
    route = frozenset(value)
    moves: dict[Cell, tuple[Cell, ...]] = {}
    for c in sorted(route):
        if c == targets[-1]:
            moves[c] = (c,)
        else:
            moves[c] = world.step_towards(c, targets[phase[c]])
    join = nx.multi_source_dijkstra_path_length(world.graph, set(route))
    for c in world.grid.free:
        if c in route:
            continue
        moves[c] = tuple(
            n
            for n in world.pddl.edges[c]
            if abs(world.step_cost(c, n) + join[n] - join[c]) <= TIE_EPS
        )
        phase[c] = -1
    return HiderPolicy(strategy.name, targets[-1], tuple(targets), route, phase, moves)


def compile_policies(strategies: list[Strategy], world: World) -> list[HiderPolicy]:
    return [compile_policy(s, world) for s in strategies]


@dataclass(frozen=True, slots=True, eq=False)
class _CellPolicy:
    """One strategy as the core filter reads a goal: ``pi(step, done)``."""

    policy: HiderPolicy
    cells: tuple[Cell, ...]

    def pi(self, bit: int, done: int) -> float:
        """pi_g(move to ``cells[bit]`` | hider on ``cells[done]``), hider unobserved."""
        return self.policy.probability(self.cells[done], self.cells[bit])


@dataclass(frozen=True, slots=True, eq=False)
class StrategyBank:
    """The compiled strategies in the shape of the core ``PolicyBank`` that the Bayes filter
    (``cdp_symbolic.inference.belief``) reads: ``len``, ``names``, ``likelihood(bit, done)``
    and ``goals[g].pi(bit, done)``.

    The policies are Markov in the hider's cell, so the cell plays the done-set's part:
    ``done`` is the index of the hider's cell and ``bit`` that of the cell it moves to,
    in ``cells`` (the world's free cells) order.
    """

    policies: tuple[HiderPolicy, ...]
    cells: tuple[Cell, ...]
    goals: tuple[_CellPolicy, ...] = field(init=False)
    index: dict[Cell, int] = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "goals", tuple(_CellPolicy(p, self.cells) for p in self.policies))
        object.__setattr__(self, "index", {c: i for i, c in enumerate(self.cells)})

    def __len__(self) -> int:
        return len(self.policies)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.policies)

    def likelihood(self, bit: int, done: int) -> np.ndarray:
        """``pi_g(cells[bit] | cells[done])`` for every strategy g, as one vector."""
        src, dst = self.cells[done], self.cells[bit]
        return np.array([p.probability(src, dst) for p in self.policies], dtype=float)
