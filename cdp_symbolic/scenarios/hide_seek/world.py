"""The grid as a weighted graph, shortest-path distances, and a bundle of both.

The graph is the move graph of the grounded PDDL task (``grounded.GridTask``): one
edge per ground ``move`` action, orthogonal moves weight 1 and ``(diagonal a b)``
moves sqrt(2) ("diagonal transitions are weighted proportionately in path
computations", Sec. 5). Distances are symmetric.
"""

from __future__ import annotations

from dataclasses import dataclass

import networkx as nx

from cdp_symbolic.scenarios.hide_seek.grid import Cell, GridMap, Heading
from cdp_symbolic.scenarios.hide_seek.grounded import GridTask
from cdp_symbolic.scenarios.hide_seek.visibility import VisibilityTable, visibility_table

#: Tolerance when comparing path lengths made of 1s and sqrt(2)s.
TIE_EPS = 1e-9


def move_graph(gt: GridTask) -> nx.Graph:
    """Undirected graph over the free cells from the ground moves; edge attribute ``weight``."""
    graph = nx.Graph()
    graph.add_nodes_from(gt.cells)
    for (a, b), w in gt.weights.items():
        graph.add_edge(a, b, weight=w)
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
    """A map with its grounded task, graph, distances and views: what every piece needs.

    Treat ``graph`` and ``dist`` as read-only; ``World`` is shared between agents.
    """

    grid: GridMap
    pddl: GridTask
    graph: nx.Graph
    dist: dict[Cell, dict[Cell, float]]
    vis: VisibilityTable

    def moves(self, cell: Cell) -> tuple[Cell, ...]:
        """Legal destinations from ``cell`` (the ground moves, Heading order), then staying."""
        return self.pddl.edges[cell] + (cell,)

    def step_cost(self, src: Cell, dst: Cell) -> float:
        """Path weight of one move (0 for staying)."""
        return 0.0 if src == dst else self.pddl.weights[(src, dst)]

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
            for n in self.pddl.edges[src]
            if abs(self.pddl.weights[(src, n)] + row[n] - best) <= TIE_EPS
        )


def build_world(grid: GridMap, pddl: GridTask, vis: VisibilityTable | None = None) -> World:
    """Graph and all-pairs distances from the ground moves; the default visibility table."""
    graph = move_graph(pddl)
    return World(grid, pddl, graph, distance_table(graph), vis or visibility_table(grid))


def turn(pose: Pose, dst: Cell) -> Pose:
    """The pose after moving to ``dst``: heading follows the move; staying keeps it."""
    heading = Heading.of_move(pose.cell, dst)
    return Pose(dst, pose.heading if heading is None else heading)
