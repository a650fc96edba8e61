"""Read a hide-and-seek ``map.txt`` into a ``GridMap`` (errors carry ``path:line:col``).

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

import re
from pathlib import Path

from cdp_symbolic.errors import CdpInputError, suggest
from cdp_symbolic.htn.yamlread import MAX_SPEC_BYTES
from cdp_symbolic.scenarios.hide_seek.grid import (
    FLOOR,
    RESERVED,
    WALL,
    Cell,
    GridMap,
    MapObject,
)
from cdp_symbolic.textfile import read_text

_NAME = re.compile(r"[a-z][a-z0-9-]*")  # valid PDDL object names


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
                raise fail(
                    f"bad {key} name {words[2]!r}",
                    lineno,
                    raw.find(words[2]) + 1,
                    "use lower-case letters, digits and '-', starting with a letter",
                )
            decls[sym] = (key, words[2], lineno)
            tall[sym] = key == "object" and words[3] == "tall"
        elif key == "start" and len(words) == 3:
            starts.append((words[1], words[2], lineno))
        else:
            raise fail(
                f"cannot read {body.strip()!r}", lineno, 1, "expected name/object/spot/start/grid"
            )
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
    grid = GridMap(
        name,
        len(raster),
        cols,
        frozenset(walls),
        tuple(sorted(objects, key=lambda o: o.name)),
        tuple(sorted(spots)),
        source=None if path is None else str(path),
    )
    start_cells = []
    for agent, ref, lineno in starts:
        cell = grid.parse_cell(ref)
        if cell is None:
            raise fail(
                f"start cell {ref!r} is not a free cell", lineno, hint=suggest(ref, grid.names())
            )
        start_cells.append((agent, cell))
    grid = GridMap(
        grid.name,
        grid.rows,
        grid.cols,
        grid.walls,
        grid.objects,
        grid.spots,
        tuple(start_cells),
        grid.source,
    )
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
        raise CdpInputError(
            f"free cell {grid.cell_name(lost[0])} is cut off from {grid.cell_name(grid.free[0])}",
            path=path,
            line=lines[r],
            col=c + 1,
        )


def load_map(path: Path | str) -> GridMap:
    """Load ``<dir>/map.txt`` (or the given file); the default name is the folder name."""
    p = Path(path)
    file = p / "map.txt" if p.is_dir() else p
    text = read_text(file, limit=MAX_SPEC_BYTES, what="map file")  # regular, bounded
    return parse_map(text, file, default_name=file.parent.name or "map")
