"""Top-down maps of the worlds, drawn from their geometry, for the recordings.

Each world names its map builder in its registration (``WorldSpec.top_down_map``);
:func:`worlds.top_down_map` calls it and returns the map in the pixel coordinates of its
raster, so the recorder draws any registered world without knowing which one it is. A
builder reads only the world's geometry (layouts, regions, cell bounds), so no simulator
is started.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

Rgb = tuple[int, int, int]


@dataclass
class WorldMap:
    """A world's top-down map in 2-D map coordinates (``y`` down, as in the viewer).

    Attributes:
        regions: ``(label, x0, y0, x1, y1, rgb)`` rectangles, drawn in order.
        markers: ``(label, x, y, rgb)`` points (start, goal, items, guards, cube).
        to_map: ``info -> (x, y)``, the agent's map position from a step's ``info``.
        cells: grid worlds: ``state -> (x, y)`` map centre of an exact-model state.
        moves: grid worlds: ``(A, 2)`` map direction of each action, for policy arrows.
        px: pixels per map unit of the raster :func:`to_pixels` draws.
        unit: about one agent step, in pixels once in pixel coordinates (markers, lines);
            None: ``px``.
    """

    regions: list[tuple[str, float, float, float, float, Rgb]]
    markers: list[tuple[str, float, float, Rgb]]
    to_map: Callable[[dict], tuple[float, float] | None]
    cells: Callable[[tuple], tuple[float, float]] | None = None
    moves: np.ndarray | None = None
    px: float = 16.0
    unit: float | None = None


def position(info: dict) -> tuple[float, float] | None:
    """The agent's ``(x, y)`` from a step's ``info["position"]`` (None when absent)."""
    pos = info.get("position")
    return None if pos is None else (float(pos[0]), float(pos[1]))


def empty_map() -> WorldMap:
    """The map of a world that supplies none: positions only."""
    return WorldMap([], [], position, unit=1.0)


def _flipped(info: dict) -> tuple[float, float] | None:
    pos = position(info)
    return None if pos is None else (pos[0], -pos[1])


# ------------------------------------------------------------------------ the worlds


def grid_map(env) -> WorldMap:
    """Cliff-Walking and Gathering: every cell, with start, goal and items."""
    from worlds.grid import CELL_COLORS, LEGEND, MOVES

    base = env.unwrapped
    regions, markers = [], []
    marker_colors = {"S": (120, 120, 120), "G": (230, 180, 0), "I": (20, 170, 60)}
    for y in range(base.height):
        for x in range(base.width):
            char = base.cell(x, y)
            regions.append((LEGEND[char], x, y, x + 1, y + 1, CELL_COLORS[char]))
            if char in marker_colors:
                markers.append((LEGEND[char], x + 0.5, y + 0.5, marker_colors[char]))

    def to_map(info):
        pos = position(info)
        return None if pos is None else (pos[0] + 0.5, pos[1] + 0.5)

    def cells(state):
        return state[0] + 0.5, state[1] + 0.5

    return WorldMap(regions, markers, to_map, cells, MOVES.astype(float), px=16.0)


def doom_map(env=None) -> WorldMap:
    """ViZDoom navigation: rooms, the dead zone, guard alcoves, guards and the target."""
    from worlds import doom

    colors = {
        "west": (200, 200, 200),
        "east": (200, 200, 200),
        "north": (200, 200, 200),
        "dead": (200, 60, 60),
        "target": (40, 200, 60),
        "alcove": (120, 60, 60),
    }
    regions = [
        (name if name != "dead" else "dead zone", x0, -y1, x1, -y0, colors.get(name, (180,) * 3))
        for name, x0, y0, x1, y1 in doom.map_regions()
    ]
    markers = [("start", doom.START[0], -doom.START[1], (120, 120, 120))]
    markers += [("guard", x, -y, (90, 0, 0)) for x, y, _, t in doom.map_things() if t != 1]
    markers.append(("target", doom.TARGET[0], -doom.TARGET[1], (0, 140, 0)))
    # map units: a player is 32 wide
    return WorldMap(regions, markers, _flipped, px=0.25, unit=12.0)


def jaco_map(env=None) -> WorldMap:
    """Jaco grasping: the table cells, the straight line, the wall and the cube."""
    from worlds import jaco

    colors = {".": (225, 215, 190), "~": (165, 165, 175), "#": (110, 110, 110)}
    names = {".": "table", "~": "straight line", "#": "wall", "S": "start", "C": "cube"}
    rows, cols = len(jaco.LAYOUT), len(jaco.LAYOUT[0])
    regions = [("table", -0.5, -0.5, cols + 0.5, rows + 0.5, (190,) * 3)]
    markers = []
    for row, line in enumerate(jaco.LAYOUT):
        for col, char in enumerate(line):
            regions.append((names[char], col, row, col + 1, row + 1, colors.get(char, colors["."])))
            if char == "S":
                markers.append(("start", col + 0.5, row + 0.5, (120, 120, 120)))
            if char == "C":
                markers.append(("cube", col + 0.5, row + 0.5, (220, 30, 30)))

    def to_map(info):
        pos = position(info)
        if pos is None:
            return None
        row = rows - 1 - (pos[0] - jaco.X_NEAR) / jaco.CELL
        col = (jaco.Y_LEFT - pos[1]) / jaco.CELL
        return col + 0.5, row + 0.5

    return WorldMap(regions, markers, to_map, px=16.0)


def youbot_map(env=None) -> WorldMap:
    """youBot covering: the room's walls and its six floor cells."""
    from worlds import youbot

    h, w = youbot.HALF_ROOM, 0.1
    regions = [
        ("wall", -h - w, -h - w, h + w, -h, (60, 60, 160)),
        ("wall", -h - w, h, h + w, h + w, (160, 60, 60)),
        ("wall", -h - w, -h, -h, h, (60, 160, 60)),
        ("wall", h, -h, h + w, h, (160, 160, 60)),
    ]
    for cell in range(youbot.NUM_CELLS):
        x0, x1, y0, y1 = youbot.cell_bounds(cell)
        shade = 215 if (cell + cell // youbot.COLS) % 2 == 0 else 185
        regions.append((f"cell {cell}", x0, -y1, x1, -y0, (shade,) * 3))
    markers = [("start", youbot.START[0], -youbot.START[1], (120, 120, 120))]
    # metres; a forward step is 0.25 m
    return WorldMap(regions, markers, _flipped, px=60.0, unit=15.0)


# ------------------------------------------------------------------ pixel coordinates


def to_pixels(wmap: WorldMap, px: float | None = None, unit: float | None = None) -> WorldMap:
    """The same map in the pixel coordinates of its raster (``px`` pixels per map unit,
    default the map's own, origin at the top-left corner of the regions' bounding box);
    ``unit`` is the size in pixels of about one agent step, for markers and lines (default
    the map's own, else ``px``)."""
    px = wmap.px if px is None else px
    unit = (wmap.unit if wmap.unit is not None else px) if unit is None else unit
    if not wmap.regions:
        return wmap
    x0 = min(r[1] for r in wmap.regions)
    y0 = min(r[2] for r in wmap.regions)

    def pt(p):
        return None if p is None else ((p[0] - x0) * px, (p[1] - y0) * px)

    regions = [
        (r[0], (r[1] - x0) * px, (r[2] - y0) * px, (r[3] - x0) * px, (r[4] - y0) * px, r[5])
        for r in wmap.regions
    ]
    markers = [(m[0], *pt(m[1:3]), m[3]) for m in wmap.markers]
    cells = (lambda s: pt(wmap.cells(s))) if wmap.cells is not None else None
    moves = wmap.moves * px if wmap.moves is not None else None
    to_map = wmap.to_map
    return WorldMap(regions, markers, lambda info: pt(to_map(info)), cells, moves, px, unit)


def raster(wmap: WorldMap) -> np.ndarray:
    """``(H, W, 3)`` uint8 picture of a pixel-coordinate map's regions, filled in order."""
    w = int(math.ceil(max(r[3] for r in wmap.regions)))
    h = int(math.ceil(max(r[4] for r in wmap.regions)))
    img = np.full((h, w, 3), 255, np.uint8)
    for _, x0, y0, x1, y1, color in wmap.regions:
        img[max(0, round(y0)) : round(y1), max(0, round(x0)) : round(x1)] = color
    return img
