"""Grid maps for hide-and-seek (Sec. 5, "Implementation Details"): cells and headings.

Cells are ``(row, col)`` from the top left, named ``c<row>_<col>`` (two digits each) as
in the PDDL problems. Free cells are floor and spot cells; walls and furniture block
movement, walls and tall furniture block sight, and beyond the border is wall.
``mapfile.load_map`` reads a ``map.txt`` into a ``GridMap``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

Cell = tuple[int, int]
WALL, FLOOR = "#", "."
AGENTS = ("hider", "seeker")
RESERVED = frozenset(AGENTS)


class Heading(IntEnum):
    """The eight compass headings; an agent faces the direction of its last move."""

    N = 0
    NE = 1
    E = 2
    SE = 3
    S = 4
    SW = 5
    W = 6
    NW = 7

    @property
    def delta(self) -> Cell:
        """(d_row, d_col) of one step this way (north is row - 1)."""
        return _DELTAS[self]

    @classmethod
    def of_move(cls, src: Cell, dst: Cell) -> Heading | None:
        """Heading of a one-cell move, None for staying put."""
        return _BY_DELTA.get((_sign(dst[0] - src[0]), _sign(dst[1] - src[1])))


_DELTAS: tuple[Cell, ...] = ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))


_BY_DELTA: dict[Cell, Heading] = {d: Heading(i) for i, d in enumerate(_DELTAS)}


def _sign(x: int) -> int:
    return (x > 0) - (x < 0)


@dataclass(frozen=True, slots=True)
class MapObject:
    """A piece of furniture: its raster symbol, name and cells."""

    symbol: str
    name: str
    tall: bool
    cells: frozenset[Cell]


@dataclass(frozen=True, slots=True)
class GridMap:
    """An immutable raster map; ``free`` lists the walkable cells in row-major order."""

    name: str
    rows: int
    cols: int
    walls: frozenset[Cell]
    objects: tuple[MapObject, ...]
    spots: tuple[tuple[str, Cell], ...] = ()
    starts: tuple[tuple[str, Cell], ...] = ()
    source: str | None = field(default=None, compare=False)
    free: tuple[Cell, ...] = field(init=False, repr=False)
    blocked: frozenset[Cell] = field(init=False, repr=False)
    opaque: frozenset[Cell] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        furniture = frozenset(c for o in self.objects for c in o.cells)
        tall = frozenset(c for o in self.objects if o.tall for c in o.cells)
        blocked = self.walls | furniture
        cells = [(r, c) for r in range(self.rows) for c in range(self.cols)]
        object.__setattr__(self, "blocked", blocked)
        object.__setattr__(self, "opaque", self.walls | tall)
        object.__setattr__(self, "free", tuple(c for c in cells if c not in blocked))

    def in_bounds(self, cell: Cell) -> bool:
        return 0 <= cell[0] < self.rows and 0 <= cell[1] < self.cols

    def is_free(self, cell: Cell) -> bool:
        return self.in_bounds(cell) and cell not in self.blocked

    def is_opaque(self, cell: Cell) -> bool:
        """Walls, tall furniture and everything beyond the border block sight."""
        return not self.in_bounds(cell) or cell in self.opaque

    def neighbours(self, cell: Cell) -> tuple[Cell, ...]:
        """Free 8-neighbours, in Heading order; a diagonal needs both orthogonals free.

        The map generator's adjacency rule (``pddl_export``); the game itself moves by
        the ground PDDL actions (``grounded.GridTask``).
        """
        out = []
        r, c = cell
        for dr, dc in _DELTAS:
            nxt = (r + dr, c + dc)
            if not self.is_free(nxt):
                continue
            if dr and dc and not (self.is_free((r + dr, c)) and self.is_free((r, c + dc))):
                continue  # no corner cutting past walls or furniture
            out.append(nxt)
        return tuple(out)

    @staticmethod
    def cell_name(cell: Cell) -> str:
        return f"c{cell[0]:02d}_{cell[1]:02d}"

    def object_named(self, name: str) -> MapObject | None:
        return next((o for o in self.objects if o.name == name), None)

    def spot_named(self, name: str) -> Cell | None:
        return next((c for n, c in self.spots if n == name), None)

    def parse_cell(self, name: str) -> Cell | None:
        """The free cell called ``name`` (``c03_04`` or a spot name), else None."""
        spot = self.spot_named(name)
        if spot is not None:
            return spot
        if len(name) == 6 and name[0] == "c" and name[3] == "_":
            try:
                cell = (int(name[1:3]), int(name[4:6]))
            except ValueError:
                return None
            return cell if self.is_free(cell) else None
        return None

    def names(self) -> list[str]:
        """Every name a spec may use: objects, spots and free cells."""
        return (
            [o.name for o in self.objects]
            + [n for n, _ in self.spots]
            + [self.cell_name(c) for c in self.free]
        )
