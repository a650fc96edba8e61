"""Hide-and-seek grid maps (Sec. 5, "Implementation Details"): parse ``map.txt``.

A map file is line based; ``;`` starts a comment::

    name small-dense-room          ; optional, default: the folder name
    object B bookshelf tall        ; symbol, name, tall (blocks sight) | low
    spot 1 west-nook               ; a named floor cell (digit symbol)
    start hider c07_00             ; a PDDL problem's initial cells
    start seeker c00_07
    grid                           ; the raster follows, one row a line
    ..BB....

``#`` is a wall, ``.`` floor; every other symbol must be declared. Beyond the raster
border is wall. Object cells block movement; tall objects also block sight. Cells are
``(row, col)`` from the top left and are named ``c<row>_<col>`` (two digits each), the
names the PDDL problem uses. Free cells are floor and spot cells; they must be connected.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from enum import IntEnum
from pathlib import Path

from cdp_symbolic.errors import CdpInputError, suggest

Cell = tuple[int, int]
WALL, FLOOR = "#", "."
AGENTS = ("hider", "seeker")
RESERVED = frozenset(AGENTS)
_NAME = re.compile(r"[a-z][a-z0-9-]*")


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
        step = (_sign(dst[0] - src[0]), _sign(dst[1] - src[1]))
        return None if step == (0, 0) else cls(_DELTAS.index(step))


_DELTAS: tuple[Cell, ...] = ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))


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
        """Free 8-neighbours, in Heading order; a diagonal needs both orthogonals free."""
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
    def step_cost(src: Cell, dst: Cell) -> float:
        """Path weight of a move: diagonals are weighted proportionately (sqrt 2)."""
        return math.sqrt(2.0) if src[0] != dst[0] and src[1] != dst[1] else 1.0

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
        return [o.name for o in self.objects] + [n for n, _ in self.spots] + [
            self.cell_name(c) for c in self.free
        ]


def parse_map(text: str, path: Path | str | None = None, default_name: str = "map") -> GridMap:
    """Parse the text of a ``map.txt``; errors carry ``path:line:col``."""
    name = default_name
    decls: dict[str, tuple[str, str, int]] = {}  # symbol -> (kind, name, line)
    tall: dict[str, bool] = {}
    starts: list[tuple[str, str, int]] = []
    raster: list[tuple[int, str]] = []
    in_grid = False

    def fail(msg: str, line: int, col: int | None = None, hint: str | None = None) -> CdpInputError:
        return CdpInputError(msg, path=path, line=line, col=col, hint=hint)

    for lineno, raw in enumerate(text.splitlines(), start=1):
        body = raw.split(";", 1)[0].rstrip()
        if in_grid:
            if body.strip():
                raster.append((lineno, body.strip()))
            continue
        words = body.split()
        if not words:
            continue
        key = words[0]
        if key == "grid" and len(words) == 1:
            in_grid = True
        elif key == "name" and len(words) == 2:
            name = words[1]
        elif key in ("object", "spot") and len(words) == (4 if key == "object" else 3):
            sym = words[1]
            if len(sym) != 1 or sym in (WALL, FLOOR) or not sym.isalnum():
                raise fail(f"bad symbol {sym!r}", lineno, raw.find(sym) + 1)
            if sym in decls:
                raise fail(f"symbol {sym!r} declared twice (first on line {decls[sym][2]})", lineno)
            if key == "spot" and not sym.isdigit():
                raise fail(f"spot symbol {sym!r} must be a digit", lineno)
            if key == "object" and sym.isdigit():
                raise fail(f"object symbol {sym!r} must be a letter", lineno)
            if key == "object" and words[3] not in ("tall", "low"):
                raise fail(f"object height must be tall or low, not {words[3]!r}", lineno)
            if not _NAME.fullmatch(words[2]) or words[2] in RESERVED:
                raise fail(f"bad {key} name {words[2]!r}", lineno, raw.find(words[2]) + 1,
                           "use lower-case letters, digits and '-', starting with a letter")
            decls[sym] = (key, words[2], lineno)
            tall[sym] = key == "object" and words[3] == "tall"
        elif key == "start" and len(words) == 3:
            starts.append((words[1], words[2], lineno))
        else:
            raise fail(f"cannot read {body.strip()!r}", lineno, 1,
                       "expected name/object/spot/start/grid")
    if not raster:
        raise fail("no raster: a 'grid' line followed by rows is required", 1)
    cols = len(raster[0][1])
    walls: set[Cell] = set()
    cells_of: dict[str, set[Cell]] = {s: set() for s in decls}
    for r, (lineno, row) in enumerate(raster):
        if len(row) != cols:
            raise fail(f"row has {len(row)} cells, the first row has {cols}", lineno, len(row))
        for c, ch in enumerate(row):
            if ch == WALL:
                walls.add((r, c))
            elif ch != FLOOR:
                if ch not in decls:
                    raise fail(f"undeclared symbol {ch!r}", lineno, c + 1)
                cells_of[ch].add((r, c))
    objects, spots = [], []
    for sym, (kind, oname, lineno) in decls.items():
        cells = cells_of[sym]
        if not cells:
            raise fail(f"{kind} {oname} ({sym!r}) does not appear in the grid", lineno)
        if kind == "spot":
            if len(cells) != 1:
                raise fail(f"spot {oname} must mark exactly one cell, not {len(cells)}", lineno)
            spots.append((oname, next(iter(cells))))
        else:
            objects.append(MapObject(sym, oname, tall[sym], frozenset(cells)))
    first_line: dict[str, int] = {}
    for _, oname, lineno in decls.values():
        if oname in first_line:
            raise fail(f"name {oname!r} already used on line {first_line[oname]}", lineno)
        first_line[oname] = lineno
    grid = GridMap(name, len(raster), cols, frozenset(walls),
                   tuple(sorted(objects, key=lambda o: o.name)), tuple(sorted(spots)),
                   source=None if path is None else str(path))
    start_cells = []
    for agent, ref, lineno in starts:
        cell = grid.parse_cell(ref)
        if cell is None:
            raise fail(f"start cell {ref!r} is not a free cell", lineno,
                       hint=suggest(ref, grid.names()))
        start_cells.append((agent, cell))
    grid = GridMap(grid.name, grid.rows, grid.cols, grid.walls, grid.objects, grid.spots,
                   tuple(start_cells), grid.source)
    _check_connected(grid, path, [lineno for lineno, _ in raster])
    return grid


def _check_connected(grid: GridMap, path: Path | str | None, lines: list[int]) -> None:
    if not grid.free:
        raise CdpInputError("the map has no free cell", path=path, line=lines[0])
    seen, todo = {grid.free[0]}, [grid.free[0]]
    while todo:
        for nxt in grid.neighbours(todo.pop()):
            if nxt not in seen:
                seen.add(nxt)
                todo.append(nxt)
    lost = [c for c in grid.free if c not in seen]
    if lost:
        r, c = lost[0]
        raise CdpInputError(f"free cell {grid.cell_name(lost[0])} is cut off from "
                            f"{grid.cell_name(grid.free[0])}", path=path, line=lines[r],
                            col=c + 1)


def load_map(path: Path | str) -> GridMap:
    """Load ``<dir>/map.txt`` (or the given file); the default name is the folder name."""
    p = Path(path)
    file = p / "map.txt" if p.is_dir() else p
    try:
        text = file.read_text(encoding="utf-8")
    except OSError as err:
        raise CdpInputError(f"cannot read map: {err.strerror}", path=file) from err
    return parse_map(text, file, default_name=file.parent.name or "map")
