"""The per-cell CDP map of a hide-and-seek map (Eq. 8-9, Sec. 5 "Implementation Details").

At every free cell each strategy's next-move distribution is taken assuming the hider
does not see the seeker; ``M(cell) = sum over strategy pairs i < j of D(pi_i, pi_j)``,
and ``S_CDP = {cell : M(cell) > theta}`` (paper: count divergence, theta >= 4).
The count divergence scores a pair 1 when its prescribed moves differ, i.e. no move
is prescribed by both (tied shortest-path moves make a policy prescribe a set); for
deterministic policies this is plain "the moves differ".
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.scenarios.hide_seek.grid import Cell, GridMap
from cdp_symbolic.scenarios.hide_seek.strategies import HiderPolicy

Dist = Mapping[Cell, float]


def count_divergence(p: Dist, q: Dist) -> float:
    """1 when no move has positive probability under both, else 0."""
    return 0.0 if any(p.get(a, 0.0) > 0 for a, w in q.items() if w > 0) else 1.0


def total_variation(p: Dist, q: Dist) -> float:
    return 0.5 * l1(p, q)


def l1(p: Dist, q: Dist) -> float:
    return sum(abs(p.get(a, 0.0) - q.get(a, 0.0)) for a in set(p) | set(q))


def hellinger(p: Dist, q: Dist) -> float:
    s = sum((math.sqrt(p.get(a, 0.0)) - math.sqrt(q.get(a, 0.0))) ** 2 for a in set(p) | set(q))
    return math.sqrt(0.5 * s)


def jensen_shannon(p: Dist, q: Dist) -> float:
    """Jensen-Shannon divergence in bits (0..1)."""

    def kl(x: Dist, m: dict[Cell, float]) -> float:
        return sum(w * math.log2(w / m[a]) for a, w in x.items() if w > 0)

    m = {a: 0.5 * (p.get(a, 0.0) + q.get(a, 0.0)) for a in set(p) | set(q)}
    return 0.5 * kl(p, m) + 0.5 * kl(q, m)


DIVERGENCES: dict[str, Callable[[Dist, Dist], float]] = {
    "count": count_divergence,
    "tv": total_variation,
    "l1": l1,
    "hellinger": hellinger,
    "js": jensen_shannon,
}


def divergence_at(dists: list[Dist], divergence: str = "count") -> float:
    """M at one cell given each strategy's next-move distribution there."""
    try:
        fn = DIVERGENCES[divergence]
    except KeyError as err:
        raise CdpInputError(
            f"unknown divergence {divergence!r}", hint="choose one of " + ", ".join(DIVERGENCES)
        ) from err
    return sum(fn(dists[i], dists[j]) for i in range(len(dists)) for j in range(i + 1, len(dists)))


def cdp_map(
    grid: GridMap, policies: Iterable[HiderPolicy], divergence: str = "count"
) -> dict[Cell, float]:
    """``M(cell)`` for every free cell (history-agnostic, hider unobserved)."""
    bank = list(policies)
    return {c: divergence_at([p.distribution(c) for p in bank], divergence) for c in grid.free}


def cdp_set(values: Mapping[Cell, float], theta: float) -> frozenset[Cell]:
    """``S_CDP = {cell : M(cell) > theta}`` (Eq. 9)."""
    return frozenset(c for c, m in values.items() if m > theta)


def write_heatmap(
    grid: GridMap,
    values: Mapping[Cell, float],
    path: Path | str,
    theta: float | None = None,
    title: str | None = None,
) -> Path:
    """Save a PNG of ``values`` (blue low, red high); walls black, furniture grey.

    With ``theta`` the CDP cells (``M > theta``) are ringed. Written via temp + rename.
    """
    import matplotlib
    import numpy as np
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
    for cell in grid.walls:
        ax.add_patch(Rectangle((cell[1] - 0.5, cell[0] - 0.5), 1, 1, color="black"))
    for obj in grid.objects:
        for r, c in obj.cells:
            ax.add_patch(
                Rectangle((c - 0.5, r - 0.5), 1, 1, color="dimgray" if obj.tall else "darkgray")
            )
        r, c = min(obj.cells)
        ax.text(c, r, obj.name[:4], ha="center", va="center", fontsize=6, color="white")
    if theta is not None:
        for r, c in cdp_set(values, theta):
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
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=".png", dir=out.parent)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=120, bbox_inches="tight", format="png")
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return out
