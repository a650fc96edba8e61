"""The grid as a weighted graph, shortest-path distances, and a bundle of both.

Orthogonal moves cost 1 and diagonal moves sqrt(2) ("diagonal transitions are weighted
proportionately in path computations", Sec. 5). Distances are symmetric.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import networkx as nx

from cdp_symbolic.scenarios.hide_seek.grid import Cell, GridMap, Heading
from cdp_symbolic.scenarios.hide_seek.visibility import VisibilityTable, visibility_table

#: Tolerance when comparing path lengths made of 1s and sqrt(2)s.
TIE_EPS = 1e-9


def grid_graph(grid: GridMap) -> nx.Graph:
    """Undirected graph over the free cells; edge attribute ``weight``."""
    graph = nx.Graph()
    graph.add_nodes_from(grid.free)
    for cell in grid.free:
        for nxt in grid.neighbours(cell):
            graph.add_edge(cell, nxt, weight=grid.step_cost(cell, nxt))
    return graph


def distance_table(graph: nx.Graph) -> dict[Cell, dict[Cell, float]]:
    """All-pairs weighted shortest-path lengths (Dijkstra from every cell)."""
    return {c: dict(nx.single_source_dijkstra_path_length(graph, c)) for c in graph.nodes}


@dataclass(frozen=True, slots=True)
class Pose:
    """Where an agent stands and which way it faces."""

    cell: Cell
    heading: Heading


@dataclass(frozen=True, slots=True, eq=False)
class World:
    """A map with its graph, distances and views: what every hide-and-seek piece needs.

    Treat ``graph`` and ``dist`` as read-only; ``World`` is shared between agents.
    """

    grid: GridMap
    graph: nx.Graph
    dist: dict[Cell, dict[Cell, float]]
    vis: VisibilityTable
    _moves: dict[Cell, tuple[Cell, ...]] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        moves = {c: self.grid.neighbours(c) + (c,) for c in self.grid.free}
        object.__setattr__(self, "_moves", moves)

    def moves(self, cell: Cell) -> tuple[Cell, ...]:
        """Legal destinations from ``cell``: its free neighbours, then staying put."""
        return self._moves[cell]

    def sees(self, viewer: Pose, target: Cell) -> bool:
        index = self.vis.index
        return bool(self.vis.masks[index[viewer.cell]][viewer.heading] >> index[target] & 1)

    def step_towards(self, src: Cell, dst: Cell) -> tuple[Cell, ...]:
        """Neighbours of ``src`` on a shortest path to ``dst`` (``(src,)`` when there)."""
        if src == dst:
            return (src,)
        row = self.dist[dst]
        best = row[src]
        return tuple(
            n
            for n in self._moves[src][:-1]
            if abs(self.grid.step_cost(src, n) + row[n] - best) <= TIE_EPS
        )


def build_world(grid: GridMap, vis: VisibilityTable | None = None) -> World:
    """Graph, all-pairs distances and (unless given) the default visibility table."""
    graph = grid_graph(grid)
    return World(grid, graph, distance_table(graph), vis or visibility_table(grid))


def turn(pose: Pose, dst: Cell) -> Pose:
    """The pose after moving to ``dst``: heading follows the move; staying keeps it."""
    heading = Heading.of_move(pose.cell, dst)
    return Pose(dst, pose.heading if heading is None else heading)
