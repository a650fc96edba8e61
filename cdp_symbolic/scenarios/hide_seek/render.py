"""Pictures of an episode: ASCII frames for the terminal, an animated GIF (Pillow).

A frame shows the map (``#`` wall, furniture letters, ``.`` floor) and, in glyphs that
no map may use (:data:`GLYPHS`), the hider ``@`` and the seeker ``&`` (``!``: capture),
the seeker's field of view ``+``, the hider's ``-`` (``*`` where they overlap), the true
strategy's hiding place ``$``, both headings, and the seeker's belief top-3 (``*`` marks
the true strategy). :func:`legend` explains every glyph, furniture included.
"""

from __future__ import annotations

import io
from collections.abc import Sequence

import numpy as np

from cdp_symbolic.scenarios.hide_seek.belief import top
from cdp_symbolic.scenarios.hide_seek.episode import EpisodeResult, Frame
from cdp_symbolic.scenarios.hide_seek.game import Scenario
from cdp_symbolic.scenarios.hide_seek.grid import WALL, Cell
from cdp_symbolic.scenarios.hide_seek.world import Pose

ARROWS = ("^", "/", ">", "\\", "v", "/", "<", "\\")  # N NE E SE S SW W NW

# map files use letters (furniture), digits (spots), '#' and '.': these never clash
GLYPHS = {
    "hider": "@",
    "seeker": "&",
    "capture": "!",
    "seeker_view": "+",
    "hider_view": "-",
    "both_views": "*",
    "hiding_place": "$",
    "wall": WALL,
    "floor": ".",
}


def _frames(res: EpisodeResult) -> list[tuple[int, Pose, Pose, Frame | None]]:
    """(t, hider, seeker, frame) from the start (t = 0, no frame) to the last step."""
    out: list[tuple[int, Pose, Pose, Frame | None]] = [(0, res.start[0], res.start[1], None)]
    out += [(t, f.hider, f.seeker, f) for t, f in enumerate(res.trace, start=1)]
    return out


def _symbols(scenario: Scenario) -> dict[Cell, str]:
    grid = scenario.world.grid
    sym = {c: WALL for c in grid.walls}
    for obj in grid.objects:
        sym.update({c: obj.symbol for c in obj.cells})
    return sym


def _top3(scenario: Scenario, frame: Frame | None, truth: str) -> str:
    if frame is None or frame.belief is None:
        return "uniform"
    b = np.asarray(frame.belief)
    names = scenario.names
    return ", ".join(f"{'*' if names[i] == truth else ''}{names[i]} {b[i]:.2f}" for i in top(b, 3))


def legend(scenario: Scenario) -> str:
    """Every glyph of :func:`ascii_frames`, the map's furniture included."""
    g = GLYPHS
    parts = [
        f"{g['hider']} hider",
        f"{g['seeker']} seeker",
        f"{g['capture']} capture",
        f"{g['seeker_view']} seeker's view",
        f"{g['hider_view']} hider's view",
        f"{g['both_views']} both views",
        f"{g['hiding_place']} the hider's hiding place",
        f"{g['wall']} wall",
        f"{g['floor']} floor",
    ]
    objs = sorted({(o.symbol, o.name, o.tall) for o in scenario.world.grid.objects})
    parts += [f"{sym} {name} ({'tall' if tall else 'low'})" for sym, name, tall in objs]
    return "legend: " + ", ".join(parts)


def _wrap(text: str, font, width: int) -> list[str]:
    """Greedy word wrap to ``width`` pixels."""
    lines, line = [], ""
    for word in text.split(" "):
        cand = f"{line} {word}".strip()
        if line and font.getlength(cand) > width:
            lines.append(line)
            line = word
        else:
            line = cand
    return [*lines, line] if line else lines


def ascii_frames(scenario: Scenario, res: EpisodeResult) -> list[str]:
    """One text block per time step, the start included."""
    world = scenario.world
    grid, sym = world.grid, _symbols(scenario)
    hide = next(p.hide_cell for p in scenario.policies if p.name == res.strategy)
    blocks = []
    for t, hider, seeker, frame in _frames(res):
        s_view = world.vis.visible(seeker.cell, seeker.heading)
        h_view = world.vis.visible(hider.cell, hider.heading)
        rows = []
        for r in range(grid.rows):
            line = []
            for c in range(grid.cols):
                cell = (r, c)
                if cell == hider.cell and cell == seeker.cell:
                    ch = GLYPHS["capture"]
                elif cell == hider.cell:
                    ch = GLYPHS["hider"]
                elif cell == seeker.cell:
                    ch = GLYPHS["seeker"]
                elif cell in sym:
                    ch = sym[cell]
                elif cell == hide:
                    ch = GLYPHS["hiding_place"]
                elif cell in s_view and cell in h_view:
                    ch = GLYPHS["both_views"]
                elif cell in s_view:
                    ch = GLYPHS["seeker_view"]
                elif cell in h_view:
                    ch = GLYPHS["hider_view"]
                else:
                    ch = GLYPHS["floor"]
                line.append(ch)
            rows.append("  " + "".join(line))
        seen = "" if frame is None else ("  seen" if frame.seen else "  hidden")
        head = (
            f"t={t:3d}  hider {grid.cell_name(hider.cell)} {hider.heading.name}"
            f" {ARROWS[hider.heading]}  seeker {grid.cell_name(seeker.cell)}"
            f" {seeker.heading.name}"
            f" {ARROWS[seeker.heading]}{seen}"
        )
        blocks.append("\n".join([head, *rows, "  belief: " + _top3(scenario, frame, res.strategy)]))
    return blocks


_COLOURS = {
    "wall": (20, 20, 20),
    "tall": (105, 105, 105),
    "low": (169, 169, 169),
    "floor": (250, 250, 250),
    "seeker_view": (190, 215, 255),
    "hider_view": (255, 220, 180),
    "both": (215, 190, 235),
    "hide": (120, 200, 120),
    "hider": (210, 40, 40),
    "seeker": (30, 80, 200),
    "text": (0, 0, 0),
    "cdp": (230, 180, 0),
}


def gif_bytes(
    scenario: Scenario, res: EpisodeResult, cell_px: int = 22, frame_ms: int = 250
) -> bytes:
    """An animated GIF of the episode (CDP cells dotted gold): deterministic bytes."""
    from PIL import Image, ImageDraw, ImageFont

    world = scenario.world
    grid = world.grid
    font = ImageFont.load_default()
    tall = {c for o in grid.objects if o.tall for c in o.cells}
    low = {c for o in grid.objects if not o.tall for c in o.cells}
    hide = next(p.hide_cell for p in scenario.policies if p.name == res.strategy)
    width, line_h = max(grid.cols * cell_px, 320), 13
    frames = _frames(res)
    texts = []
    for t, hider, seeker, frame in frames:
        caught = frame is not None and hider.cell == seeker.cell
        status = f"t={t}" + ("  CAUGHT" if caught else "") + f"  truth: {res.strategy}"
        texts.append(
            _wrap(status, font, width - 8)
            + _wrap(_top3(scenario, frame, res.strategy), font, width - 8)
        )
    text_h = 4 + line_h * max(len(lines) for lines in texts)  # every frame the same size
    images = []
    for (_, hider, seeker, _frame), lines in zip(frames, texts, strict=True):
        img = Image.new("RGB", (width, grid.rows * cell_px + text_h), (255, 255, 255))
        draw = ImageDraw.Draw(img)
        s_view = world.vis.visible(seeker.cell, seeker.heading)
        h_view = world.vis.visible(hider.cell, hider.heading)
        for r in range(grid.rows):
            for c in range(grid.cols):
                cell = (r, c)
                if cell in grid.walls:
                    key = "wall"
                elif cell in tall:
                    key = "tall"
                elif cell in low:
                    key = "low"
                elif cell in s_view and cell in h_view:
                    key = "both"
                elif cell in s_view:
                    key = "seeker_view"
                elif cell in h_view:
                    key = "hider_view"
                elif cell == hide:
                    key = "hide"
                else:
                    key = "floor"
                box = (c * cell_px, r * cell_px, (c + 1) * cell_px - 1, (r + 1) * cell_px - 1)
                draw.rectangle(box, fill=_COLOURS[key], outline=(225, 225, 225))
                if cell in scenario.cdp_cells:
                    m = cell_px // 2
                    draw.ellipse(
                        (box[0] + m - 2, box[1] + m - 2, box[0] + m + 2, box[1] + m + 2),
                        fill=_COLOURS["cdp"],
                    )
        for pose, key in ((seeker, "seeker"), (hider, "hider")):
            r, c = pose.cell
            x, y = c * cell_px + cell_px // 2, r * cell_px + cell_px // 2
            rad = cell_px // 2 - 3
            draw.ellipse((x - rad, y - rad, x + rad, y + rad), fill=_COLOURS[key])
            dr, dc = pose.heading.delta
            draw.line((x, y, x + dc * (rad + 3), y + dr * (rad + 3)), fill=(0, 0, 0), width=2)
        y0 = grid.rows * cell_px + 2
        for k, line in enumerate(lines):
            draw.text((4, y0 + k * line_h), line, fill=_COLOURS["text"], font=font)
        images.append(img.convert("P", palette=Image.Palette.ADAPTIVE, colors=64))
    buf = io.BytesIO()
    images[0].save(
        buf,
        format="GIF",
        save_all=True,
        append_images=images[1:],
        duration=frame_ms,
        loop=0,
        optimize=False,
    )
    return buf.getvalue()


def render_all(blocks: Sequence[str]) -> str:
    """ASCII frames separated by blank lines."""
    return "\n\n".join(blocks) + "\n"
