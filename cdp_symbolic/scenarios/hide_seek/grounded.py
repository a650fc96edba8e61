"""The grid as the grounded PDDL task sees it: the agents' moves and bitmask states.

Every legal move of the game is a ground ``move``/``stay`` action of
``domains/hide_and_seek/domain.pddl`` on the map's generated ``problem.pddl``; the
simulator applies them with ``GroundTask.successor``, so adjacency lives in the PDDL
alone (``grid.neighbours`` is only the generator's rule, see ``pddl_export``).
``(diagonal a b)`` facts give the sqrt(2) path weights. Headings are not fluents.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

from cdp_symbolic.errors import CdpError, CdpInputError
from cdp_symbolic.grounding import GroundTask, ground, iter_bits
from cdp_symbolic.grounding.ground import DEFAULT_MAX_GROUND_ACTIONS
from cdp_symbolic.pddl import load_domain
from cdp_symbolic.scenarios.hide_seek.grid import AGENTS, Cell, GridMap, Heading
from cdp_symbolic.scenarios.hide_seek.pddl_export import problem_pddl

MOVE, STAY = "move", "stay"


class IllegalMoveError(CdpError):
    """An agent asked for a cell that no applicable ground action leads to."""


@dataclass(frozen=True, slots=True, eq=False)
class GridTask:
    """A grounded hide-and-seek task indexed by cells.

    ``edges`` maps each free cell to its move destinations (Heading order), the same
    for both agents; ``weights[(a, b)]`` is 1 or sqrt(2); ``action[(agent, a, b)]`` is
    the index of the ground action taking ``agent`` from ``a`` to ``b`` (``a == b``:
    ``stay``); ``at_bit[(agent, c)]`` is the bit of ``(at agent c)``.
    """

    task: GroundTask
    cells: tuple[Cell, ...]
    edges: dict[Cell, tuple[Cell, ...]]
    weights: dict[tuple[Cell, Cell], float]
    action: dict[tuple[str, Cell, Cell], int]
    at_bit: dict[tuple[str, Cell], int]
    at_masks: dict[str, tuple[int, dict[int, Cell]]]

    def state(self, hider: Cell, seeker: Cell) -> int:
        """The static facts of the problem plus both agents' positions."""
        t = self.task
        return (
            t.init & t.static_mask
            | 1 << self.at_bit[("hider", hider)]
            | 1 << self.at_bit[("seeker", seeker)]
        )

    def cell_of(self, state: int, agent: str) -> Cell:
        """Where ``agent`` stands in ``state`` (its one true ``at`` atom)."""
        mask, cell_at = self.at_masks[agent]
        bits = list(iter_bits(state & mask))
        if len(bits) != 1:
            raise IllegalMoveError(f"{agent} stands on {len(bits)} cells in the state")
        return cell_at[bits[0]]

    def move(self, state: int, agent: str, dst: Cell) -> int:
        """Apply the ground action taking ``agent`` to ``dst``; refuse an inapplicable one."""
        src = self.cell_of(state, agent)
        index = self.action.get((agent, src, dst))
        if index is None or not self.task.actions[index].applicable(state):
            name = f"{GridMap.cell_name(src)} -> {GridMap.cell_name(dst)}"
            raise IllegalMoveError(f"{agent}: no applicable ground action {name}")
        return self.task.successor(state, index)

    def step(self, agent: str, src: Cell, dst: Cell) -> str:
        """The s-expression of the move (agent removed), e.g. ``(move c00_01 c00_02)``."""
        return self.task.actions[self.action[(agent, src, dst)]].step


def grid_task(task: GroundTask, grid: GridMap, where: Path | str | None = None) -> GridTask:
    """Index a grounded task by the cells of ``grid``; refuse a problem that disagrees."""
    by_name = {GridMap.cell_name(c): c for c in grid.free}
    cells = tuple(grid.free)
    hint = "regenerate it: python tools/make_grid_pddl.py <map>/map.txt"
    declared = {o for o, t in task.objects if t == "cell"}
    if declared != set(by_name) or set(task.agents) != set(AGENTS):
        raise CdpInputError(
            "problem.pddl does not match map.txt (cells or agents differ)", path=where, hint=hint
        )
    facts = task.state_atoms(task.init)
    diagonal = {tuple(a[1:-1].split()[1:]) for a in facts if a.startswith("(diagonal ")}
    action: dict[tuple[str, Cell, Cell], int] = {}
    out: dict[str, dict[Cell, list[Cell]]] = {a: {c: [] for c in cells} for a in AGENTS}
    for i, act in enumerate(task.actions):
        if act.schema == MOVE:
            src, dst = by_name[act.args[0]], by_name[act.args[1]]
        elif act.schema == STAY:
            src = dst = by_name[act.args[0]]
        else:
            continue
        assert act.agent is not None
        action[(act.agent, src, dst)] = i
        if src != dst:
            out[act.agent][src].append(dst)
    edges = {c: tuple(sorted(out["hider"][c], key=lambda d: _heading(c, d))) for c in cells}
    if any(sorted(out["seeker"][c]) != sorted(edges[c]) for c in cells):
        raise CdpInputError("hider and seeker have different moves", path=where, hint=hint)
    weights = {
        (a, b): math.sqrt(2.0) if (GridMap.cell_name(a), GridMap.cell_name(b)) in diagonal else 1.0
        for a in cells
        for b in edges[a]
    }
    at_bit = {}
    for agent in AGENTS:
        for cell in cells:
            bit = task.atom_index(f"(at {agent} {GridMap.cell_name(cell)})")
            if bit is None or (agent, cell, cell) not in action:
                raise CdpInputError(f"{agent} cannot stand on {GridMap.cell_name(cell)}", where)
            at_bit[(agent, cell)] = bit
    at_masks = {}
    for agent in AGENTS:
        cell_at = {at_bit[(agent, c)]: c for c in cells}
        at_masks[agent] = (sum(1 << b for b in cell_at), cell_at)
    return GridTask(task, cells, edges, weights, action, at_bit, at_masks)


def _heading(src: Cell, dst: Cell) -> int:
    heading = Heading.of_move(src, dst)
    return -1 if heading is None else int(heading)


def ground_map(
    map_dir: Path | str, grid: GridMap, *, max_ground_actions: int = DEFAULT_MAX_GROUND_ACTIONS
) -> GridTask:
    """Read and ground ``map_dir``'s ``domain.pddl`` + ``problem.pddl`` (the committed ones)."""
    model = load_domain(map_dir)
    return grid_task(ground(model, max_ground_actions), grid, model.problem_path)


def ground_grid(grid: GridMap, domain_file: Path | str) -> GridTask:
    """Ground an in-memory map: its generated problem next to a copy of ``domain_file``."""
    with tempfile.TemporaryDirectory(prefix="hide-seek-") as tmp:
        folder = Path(tmp)
        (folder / "domain.pddl").write_bytes(Path(domain_file).read_bytes())
        (folder / "problem.pddl").write_text(problem_pddl(grid), encoding="utf-8")
        return ground_map(folder, grid)


def moves_from_state(gt: GridTask, state: int, agent: str) -> list[Cell]:
    """Destinations of the ground actions of ``agent`` applicable in ``state``."""
    acts = gt.task.actions
    return [
        gt.cell_of(gt.task.successor(state, i), agent)
        for i in gt.task.applicable(state)
        if acts[i].agent == agent
    ]
