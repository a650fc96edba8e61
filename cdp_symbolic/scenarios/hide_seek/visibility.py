"""Field of view and line of sight on the raster grid (Sec. 5, "Implementation Details").

An agent at cell ``a`` facing heading ``h`` sees free cell ``b`` when

* ``b`` lies in its field of view: the angle between ``h`` and ``b - a`` (cell centres)
  is at most ``half_angle_deg`` (default 45, a 90-degree cone; its edges count as
  inside), and ``|b - a| <= max_range`` if a range is given; and
* the segment between the two cell centres is clear: no cell it passes through
  (supercover ray cast) is opaque, and where it passes exactly through a grid corner
  the two cells touching that corner are not both opaque.

An agent always sees its own cell. Line of sight is symmetric; the field of view is not.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field

from cdp_symbolic.scenarios.hide_seek.grid import Cell, GridMap, Heading

HALF_ANGLE_DEG = 45.0


def supercover(a: Cell, b: Cell) -> Iterator[tuple[Cell, tuple[Cell, Cell] | None]]:
    """Cells the centre-to-centre segment ``a -> b`` enters, in order (``b`` last).

    Each cell comes with the pair of side cells when the step crossed a grid corner
    exactly (a diagonal step), else None. Integer arithmetic: exact and reversible.
    """
    (r, c), (r1, c1) = a, b
    nr, nc = abs(r1 - r), abs(c1 - c)
    sr, sc = (r1 > r) - (r1 < r), (c1 > c) - (c1 < c)
    ir = ic = 0
    while ir < nr or ic < nc:
        # compare the ray parameters of the next column and row boundaries
        decision = (1 + 2 * ic) * nr - (1 + 2 * ir) * nc
        if decision == 0:
            sides = ((r, c + sc), (r + sr, c))
            r, c, ir, ic = r + sr, c + sc, ir + 1, ic + 1
            yield (r, c), sides
        elif decision < 0:
            c, ic = c + sc, ic + 1
            yield (r, c), None
        else:
            r, ir = r + sr, ir + 1
            yield (r, c), None


def line_of_sight(grid: GridMap, a: Cell, b: Cell) -> bool:
    """True when nothing opaque lies strictly between the centres of ``a`` and ``b``."""
    for cell, sides in supercover(a, b):
        if sides is not None and grid.is_opaque(sides[0]) and grid.is_opaque(sides[1]):
            return False
        if cell != b and grid.is_opaque(cell):
            return False
    return True


def in_field_of_view(
    viewer: Cell,
    heading: Heading,
    target: Cell,
    half_angle_deg: float = HALF_ANGLE_DEG,
    max_range: float | None = None,
) -> bool:
    """Is ``target`` inside the view cone of ``viewer`` facing ``heading`` (sight ignored)?"""
    dr, dc = target[0] - viewer[0], target[1] - viewer[1]
    if dr == 0 and dc == 0:
        return True
    dist = math.hypot(dr, dc)
    if max_range is not None and dist > max_range + 1e-9:
        return False
    hr, hc = heading.delta
    cos = (dr * hr + dc * hc) / (dist * math.hypot(hr, hc))
    return cos >= math.cos(math.radians(half_angle_deg)) - 1e-9


@dataclass(frozen=True, slots=True)
class VisibilityTable:
    """Precomputed views: bitmasks over ``cells`` (the grid's free cells, in order).

    ``masks[i][h]`` has bit ``j`` set when an agent on ``cells[i]`` facing ``Heading(h)``
    sees ``cells[j]``; ``sight[i]`` is line of sight regardless of heading.
    """

    cells: tuple[Cell, ...]
    masks: tuple[tuple[int, ...], ...]
    sight: tuple[int, ...]
    index: dict[Cell, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "index", {c: i for i, c in enumerate(self.cells)})

    def mask(self, viewer: Cell, heading: Heading) -> int:
        return self.masks[self.index[viewer]][heading]

    def cells_of(self, mask: int) -> frozenset[Cell]:
        return frozenset(c for i, c in enumerate(self.cells) if mask >> i & 1)

    def visible(self, viewer: Cell, heading: Heading) -> frozenset[Cell]:
        """The free cells seen from ``viewer`` facing ``heading``."""
        return self.cells_of(self.mask(viewer, heading))

    def sees(self, viewer: Cell, heading: Heading, target: Cell) -> bool:
        return bool(self.masks[self.index[viewer]][heading] >> self.index[target] & 1)

    def in_sight(self, a: Cell, b: Cell) -> bool:
        """Line of sight between two free cells, whatever the headings."""
        return bool(self.sight[self.index[a]] >> self.index[b] & 1)

    def score(self, cell: Cell) -> int:
        """Visibility score: how many (cell, heading) poses see ``cell`` (paper, Sec. 5)."""
        bit = 1 << self.index[cell]
        return sum(1 for row in self.masks for m in row if m & bit)


def visibility_table(
    grid: GridMap, half_angle_deg: float = HALF_ANGLE_DEG, max_range: float | None = None
) -> VisibilityTable:
    """Ray-cast every pair of free cells once and cut the eight view cones."""
    cells = grid.free
    n = len(cells)
    sight = [1 << i for i in range(n)]
    for i in range(n):
        for j in range(i + 1, n):
            if line_of_sight(grid, cells[i], cells[j]):
                sight[i] |= 1 << j
                sight[j] |= 1 << i
    masks = []
    for i, viewer in enumerate(cells):
        row = []
        for heading in Heading:
            m = 0
            for j, target in enumerate(cells):
                if sight[i] >> j & 1 and in_field_of_view(
                    viewer, heading, target, half_angle_deg, max_range
                ):
                    m |= 1 << j
            row.append(m)
        masks.append(tuple(row))
    return VisibilityTable(cells, tuple(masks), tuple(sight))
