"""The per-cell CDP map of a hide-and-seek map (Eq. 8-9, Sec. 5 "Implementation Details").

At every free cell each strategy's next-move distribution is taken assuming the hider
does not see the seeker; the rows over the cell's legal moves go to the core
``informativeness`` (``M(cell) = sum over strategy pairs i < j of D(pi_i, pi_j)`` with
``D`` from the core ``DIVERGENCES``), and ``S_CDP = {cell : M(cell) > theta}``.
The paper's count divergence appears in its set form ``disjoint``: tied shortest-path
moves make a policy prescribe a set, and a pair counts when the sets share no move
(for deterministic policies the plain ``count``).
"""

from __future__ import annotations

import io
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np

from cdp_symbolic.artifacts import write_file_atomic
from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.inference.cdp import cdp_set as core_cdp_set
from cdp_symbolic.inference.cdp import informativeness
from cdp_symbolic.inference.divergence import COUNT_THETA, DIVERGENCES
from cdp_symbolic.scenarios.hide_seek.grid import Cell, GridMap
from cdp_symbolic.scenarios.hide_seek.strategies import HiderPolicy
from cdp_symbolic.scenarios.hide_seek.world import World

#: At most this share of the free cells may be CDPs (the theta rule, ``choose_theta``).
CDP_SHARE = 0.2


def move_matrix(world: World, policies: Iterable[HiderPolicy], cell: Cell) -> np.ndarray:
    """Rows: each strategy's next-move distribution at ``cell`` over ``world.moves(cell)``."""
    moves = world.moves(cell)
    return np.array([[p.probability(cell, m) for m in moves] for p in policies], dtype=float)


def cdp_map(
    world: World, policies: Iterable[HiderPolicy], divergence: str = "disjoint"
) -> dict[Cell, float]:
    """``M(cell)`` for every free cell (history-agnostic, hider unobserved)."""
    if divergence not in DIVERGENCES:
        raise CdpInputError(
            f"unknown divergence {divergence!r}", hint="choose one of " + ", ".join(DIVERGENCES)
        )
    bank = list(policies)
    return {c: informativeness(move_matrix(world, bank, c), divergence) for c in world.grid.free}


def cdp_set(values: Mapping[Cell, float], theta: float) -> frozenset[Cell]:
    """``S_CDP = {cell : M(cell) > theta}`` (Eq. 9, the core ``cdp_set``)."""
    return frozenset(core_cdp_set(dict(values), theta))


def choose_theta(values: Mapping[Cell, float], divergence: str = "disjoint") -> float:
    """The documented rule: the least theta leaving at most ``CDP_SHARE`` of the cells above.

    Count forms: the least integer theta >= 4 (the paper's theta = 4 was set for its
    own maps; on ours 4 marks nearly every cell). Other divergences: the least of 0 and
    the M values that does.
    """
    vals = sorted(values.values())
    limit = CDP_SHARE * len(vals)

    def above(t: float) -> int:
        return sum(v > t for v in vals)

    if DIVERGENCES[divergence].count_form:
        theta = COUNT_THETA
        while above(theta) > limit:
            theta += 1.0
        return theta
    return next(t for t in [0.0, *vals] if above(t) <= limit)


def heatmap_png(
    grid: GridMap,
    values: Mapping[Cell, float],
    theta: float | None = None,
    title: str | None = None,
) -> bytes:
    """A PNG of ``values`` (blue low, red high); walls black, furniture grey.

    With ``theta`` the CDP cells (``M > theta``) are ringed. Same input, same bytes.
    """
    import matplotlib
    from matplotlib.figure import Figure  # Agg canvas, no pyplot state
    from matplotlib.patches import Rectangle

    img = np.full((grid.rows, grid.cols), np.nan)
    for (r, c), v in values.items():
        img[r, c] = v
    fig = Figure(figsize=(0.45 * grid.cols + 2.0, 0.45 * grid.rows + 1.0))
    ax = fig.subplots()
    cmap = matplotlib.colormaps["coolwarm"].with_extremes(bad="white")
    shown = ax.imshow(img, cmap=cmap, vmin=0.0, vmax=max(max(values.values(), default=1.0), 1e-9))
    fig.colorbar(shown, ax=ax, label="M (policy divergence)")
    for cell in sorted(grid.walls):
        ax.add_patch(Rectangle((cell[1] - 0.5, cell[0] - 0.5), 1, 1, color="black"))
    for obj in grid.objects:
        for r, c in sorted(obj.cells):
            ax.add_patch(
                Rectangle((c - 0.5, r - 0.5), 1, 1, color="dimgray" if obj.tall else "darkgray")
            )
        r, c = min(obj.cells)
        ax.text(c, r, obj.name[:4], ha="center", va="center", fontsize=6, color="white")
    if theta is not None:
        for r, c in sorted(cdp_set(values, theta)):
            ax.add_patch(
                Rectangle(
                    (c - 0.45, r - 0.45), 0.9, 0.9, fill=False, edgecolor="gold", linewidth=1.5
                )
            )
    ax.set_xticks(range(grid.cols))
    ax.set_yticks(range(grid.rows))
    ax.tick_params(labelsize=6)
    ax.set_title(
        title or f"{grid.name}: CDP map" + ("" if theta is None else f" (theta={theta:g})")
    )
    buf = io.BytesIO()
    fig.savefig(buf, dpi=120, bbox_inches="tight", format="png", metadata={"Software": None})
    return buf.getvalue()


def write_heatmap(
    grid: GridMap,
    values: Mapping[Cell, float],
    path: Path | str,
    theta: float | None = None,
    title: str | None = None,
) -> Path:
    """``heatmap_png`` saved to ``path`` via a temporary file and a rename."""
    out = Path(path)
    write_file_atomic(out, heatmap_png(grid, values, theta, title))
    return out
