"""ViZDoom navigation of the paper (Section VI-A, Fig. 7(c)): reach the target, avoid the dead zone.

The world runs the real Doom engine (PyPI ``vizdoom``, with the Freedoom 2 IWAD that ships
in its wheel) on a map of our own. The map is data: axis-aligned rectangles painted into a
UDMF ``TEXTMAP`` (``namespace = "zdoom"``), written at run time with a ``DECORATE`` lump into
a PWAD in a temporary folder (nothing binary is committed; the engine builds the BSP nodes
itself). Coordinates are Doom map units (a player is 32 wide), ``y`` points north, angles are
degrees counter-clockwise from east.

::

        y=448 +-----------+---------------------------+-----------+
              | west room |  north hall (safe route)  | east room |
        y=320 |           +---------------------------+           |
              |           |  rock   [N] [N] [N]  rock |           |
        y=128 |           +---------------------------+   +---+   |
              |  S ->     |  dead zone (red corridor) |   | T |   |
          y=0 +-----------+---------------------------+---+---+---+
                          |      [S]   [S]   [S]      |
                         x=256                       x=768      x=1024

``S`` start (128, 64), facing east, down the corridor. ``T`` target (896, 64), a bright green
floor pad; reaching within 64 units of its centre is the goal. ``[S]``/``[N]``: six
alcoves, three in the south wall and three in the north wall of the corridor (opening onto
it), each holding a shotgun guy behind an impassable line. The short route runs straight
east through the red corridor (about 23 agent steps when it survives); the safe route goes
north through the west room, east along the north hall and south through the east room
(65 steps for the scripted policy), like the safe path around the cliff of
:class:`worlds.grid.CliffWalking`. The horizon of 300 steps is about 4.6 times the safe
route (the paper: "about six times" its optimal path).

Why this map and not a stock scenario: ``deadly_corridor`` has no safe way round and
``my_way_home`` has no monsters, and the paper's task needs both a risky shortcut and a safe
detour. The dead zone is made by geometry, not by a script: a guard stands 24 units behind
the mouth of a 48-unit alcove, so it sees (and shoots) only within a cone out of the alcove;
the alcoves sit in the middle of the corridor, where no line of sight out of a cone leaves
the corridor, so the start, the halls and the target are never in view. The guards are stock
``ShotgunGuy`` with three changes in ``DECORATE``: ``ReactionTime 0`` (the stock guard
waits 8 chase steps after waking, long enough for a walker to slip past unharmed),
``Speed 0`` (it stays in its alcove) and ``+INVULNERABLE`` (pellets from the opposite wall do
not start infighting). Measured here: walking straight through from the start killed 53 of
100 seeds (the spread of the pellets, and so the risk, grows with distance and with time in
view); a player that stops in the middle of the corridor died within 3-23 agent steps (40
of 40 seeds).

Engine notes: each environment writes its WAD and a fresh ``_vizdoom.ini`` (stock defaults,
so nothing from a user's ini leaks in) into its own temporary folder, removed by
:meth:`DoomNavigation.close` (or at garbage collection). ViZDoom itself creates an empty
``_vizdoom`` folder in the current working directory; that path is hard-wired in the
engine. The engine ignores input during a level's first 8 tics, so each episode starts at
tic 10 (``START_TICS``); the guards cannot see the start, so nothing happens meanwhile.
"""

from __future__ import annotations

import math
import os
import struct
import tempfile
import weakref
from pathlib import Path

import cv2
import gymnasium as gym
import numpy as np
import vizdoom as vzd
from gymnasium import spaces

from worlds.arguments import check_common

FORWARD, TURN_LEFT, TURN_RIGHT = 0, 1, 2
ACTIONS = ("forward", "turn left", "turn right")

# -- the map ---------------------------------------------------------------------------------
# Sectors: floor and ceiling flats, wall texture (of the one-sided walls facing into it),
# light level; "closet" sectors are fenced off from the others by impassable lines.
SECTORS: dict[str, dict] = {
    "west": {"ftex": "FLOOR0_1", "ctex": "CEIL1_1", "wall": "STARTAN2", "light": 192},
    "north": {"ftex": "FLOOR0_1", "ctex": "CEIL1_1", "wall": "STONE2", "light": 192},
    "east": {"ftex": "FLOOR0_1", "ctex": "CEIL1_1", "wall": "BROWN1", "light": 192},
    "dead": {"ftex": "FLAT5_3", "ctex": "CEIL1_1", "wall": "REDWALL", "light": 160},
    "alcove": {"ftex": "FLAT5_3", "ctex": "CEIL1_1", "wall": "REDWALL", "light": 160},
    "target": {"ftex": "GRASS1", "ctex": "CEIL1_1", "wall": "BROWN1", "light": 255},
}
CLOSETS = frozenset({"alcove"})
CEILING = 128
BOUNDS = (0.0, 0.0, 1024.0, 448.0)  # walkable bounding box (x0, y0, x1, y1)
DEAD_ZONE = (256.0, 0.0, 768.0, 128.0)  # the red corridor
START = (128.0, 64.0, 0.0)  # x, y, angle
TARGET = (896.0, 64.0)
TARGET_RADIUS = 64.0
PAD_HALF = 45  # the green pad: a square inscribed in the target circle
ALCOVE_HALF, ALCOVE_DEPTH, GUARD_DEPTH = 24, 96, 24
SOUTH_GUARDS = (424, 520, 616)
NORTH_GUARDS = (440, 520, 600)
START_TICS = 10  # engine tics played (no input) before the first observation
GUARD_TYPE = 30001  # DoomEdNum of the DECORATE guard below
# Waypoints of the safe route (scripted policy).
WEST_WAYPOINT = (128.0, 384.0)
EAST_WAYPOINT = (896.0, 384.0)

DECORATE = f"""\
actor DeadZoneGuard : ShotgunGuy {GUARD_TYPE}
{{
  ReactionTime 0
  Speed 0
  +INVULNERABLE
}}
"""


def map_regions() -> list[tuple[str, int, int, int, int]]:
    """The map as painted rectangles ``(sector, x0, y0, x1, y1)``; later ones paint over."""
    regions = [
        ("west", 0, 0, 256, 448),
        ("dead", 256, 0, 768, 128),
        ("east", 768, 0, 1024, 448),
        ("north", 256, 320, 768, 448),
    ]
    tx, ty, top = int(TARGET[0]), int(TARGET[1]), int(DEAD_ZONE[3])
    regions.append(("target", tx - PAD_HALF, ty - PAD_HALF, tx + PAD_HALF, ty + PAD_HALF))
    for x in SOUTH_GUARDS:
        regions.append(("alcove", x - ALCOVE_HALF, -ALCOVE_DEPTH, x + ALCOVE_HALF, 0))
    for x in NORTH_GUARDS:
        regions.append(("alcove", x - ALCOVE_HALF, top, x + ALCOVE_HALF, top + ALCOVE_DEPTH))
    return regions


def map_things() -> list[tuple[float, float, int, int]]:
    """Things ``(x, y, angle, type)``: the player start and the six guards."""
    things = [(START[0], START[1], int(START[2]), 1)]
    things += [(float(x), float(-GUARD_DEPTH), 90, GUARD_TYPE) for x in SOUTH_GUARDS]
    top = DEAD_ZONE[3]
    things += [(float(x), top + GUARD_DEPTH, 270, GUARD_TYPE) for x in NORTH_GUARDS]
    return things


def _paint_cells(regions) -> tuple[list[int], list[int], dict[tuple[int, int], str]]:
    """Cut the plane along every rectangle edge; label each cell by its last cover."""
    xs = sorted({v for _, x0, _, x1, _ in regions for v in (x0, x1)})
    ys = sorted({v for _, _, y0, _, y1 in regions for v in (y0, y1)})
    label: dict[tuple[int, int], str] = {}
    for i in range(len(xs) - 1):
        for j in range(len(ys) - 1):
            cx, cy = (xs[i] + xs[i + 1]) / 2, (ys[j] + ys[j + 1]) / 2
            for name, x0, y0, x1, y1 in regions:
                if x0 < cx < x1 and y0 < cy < y1:
                    label[i, j] = name
    return xs, ys, label


class _Linedefs:
    """Vertices, linedefs and sidedefs of a UDMF map, collected edge by edge."""

    def __init__(self, sectors: dict[str, dict], closets: frozenset[str]):
        self.sectors, self.names, self.closets = sectors, list(sectors), closets
        self.vertices: dict[tuple[int, int], int] = {}
        self.lines: list[str] = []
        self.sides: list[str] = []

    def vertex(self, p: tuple[int, int]) -> int:
        return self.vertices.setdefault(p, len(self.vertices))

    def side(self, name: str, wall: bool) -> int:
        tex = f' texturemiddle = "{self.sectors[name]["wall"]}";' if wall else ""
        self.sides.append(f"sidedef {{ sector = {self.names.index(name)};{tex} }}")
        return len(self.sides) - 1

    def edge(self, front: str | None, back: str | None, p, q) -> None:
        """The line between two cells; ``front`` lies to the right of p -> q (Doom's rule)."""
        if front == back:
            return
        if front is None:
            front, back, p, q = back, None, q, p
        head = f"linedef {{ v1 = {self.vertex(p)}; v2 = {self.vertex(q)}; "
        if back is None:  # a wall
            self.lines.append(head + f"sidefront = {self.side(front, True)}; blocking = true; }}")
            return
        fence = " blocking = true;" if (front in self.closets) != (back in self.closets) else ""
        self.lines.append(
            head + f"sidefront = {self.side(front, False)}; sideback = {self.side(back, False)};"
            f" twosided = true;{fence} }}"
        )


def paint_textmap(
    regions: list[tuple[str, int, int, int, int]],
    things: list[tuple[float, float, int, int]],
    sectors: dict[str, dict] = SECTORS,
    closets: frozenset[str] = CLOSETS,
) -> str:
    """UDMF ``TEXTMAP`` text of a map painted from rectangles.

    The plane is cut into cells along every rectangle edge; each cell takes the sector of
    the last rectangle covering it (or stays solid rock). A line is drawn wherever two cells
    differ: one-sided (a wall) next to rock, two-sided between two sectors, and impassable
    between a closet sector and any other.
    """
    xs, ys, label = _paint_cells(regions)
    udmf = _Linedefs(sectors, closets)
    nx, ny = len(xs) - 1, len(ys) - 1
    for i in range(nx + 1):  # vertical edges, drawn northwards: the cell to the east is front
        for j in range(ny):
            p, q = (xs[i], ys[j]), (xs[i], ys[j + 1])
            udmf.edge(label.get((i, j)), label.get((i - 1, j)), p, q)
    for j in range(ny + 1):  # horizontal edges, drawn eastwards: the cell to the south is front
        for i in range(nx):
            p, q = (xs[i], ys[j]), (xs[i + 1], ys[j])
            udmf.edge(label.get((i, j - 1)), label.get((i, j)), p, q)

    out = ['namespace = "zdoom";']
    out += [f"vertex {{ x = {float(x)}; y = {float(y)}; }}" for (x, y) in udmf.vertices]
    out += udmf.lines + udmf.sides
    for name in udmf.names:
        s = sectors[name]
        out.append(
            f"sector {{ heightfloor = 0; heightceiling = {CEILING}; "
            f'texturefloor = "{s["ftex"]}"; textureceiling = "{s["ctex"]}"; '
            f"lightlevel = {s['light']}; }}"
        )
    skills = " ".join(f"skill{k} = true;" for k in range(1, 6))
    for x, y, angle, kind in things:
        out.append(
            f"thing {{ x = {float(x)}; y = {float(y)}; angle = {angle}; type = {kind}; "
            f"{skills} single = true; }}"
        )
    return "\n".join(out) + "\n"


def write_wad(path: str | Path) -> Path:
    """Write the PWAD (``DECORATE``, then ``MAP01`` with its ``TEXTMAP``) to ``path``."""
    lumps = [
        ("DECORATE", DECORATE.encode()),
        ("MAP01", b""),
        ("TEXTMAP", paint_textmap(map_regions(), map_things()).encode()),
        ("ENDMAP", b""),
    ]
    data, directory, offset = b"", b"", 12
    for name, body in lumps:
        directory += struct.pack("<ii8s", offset, len(body), name.encode())
        data += body
        offset += len(body)
    path = Path(path)
    path.write_bytes(b"PWAD" + struct.pack("<ii", len(lumps), offset) + data + directory)
    return path


def revisit_key(x: float, y: float, angle: float) -> tuple[int, int, int]:
    """The paper's revisit precision: position at 20 map units, heading at 20 degrees."""
    return (int(round(x / 20.0)), int(round(y / 20.0)), int(round(angle / 20.0)) % 18)


def in_dead_zone(x: float, y: float) -> bool:
    x0, y0, x1, y1 = DEAD_ZONE
    return x0 <= x <= x1 and y0 <= y <= y1


def _shutdown(game: vzd.DoomGame, tmp: tempfile.TemporaryDirectory) -> None:
    game.close()
    tmp.cleanup()


# 4:3 engine resolutions, smallest first; the smallest one at least image_size tall is used.
RESOLUTIONS = ((160, 120), (200, 150), (256, 192), (320, 240), (400, 300), (512, 384))
RESOLUTIONS += ((640, 480), (800, 600))


class DoomNavigation(gym.Env):
    """ViZDoom navigation of the paper (Fig. 7(c)): reach the target, avoid the dead zone.

    ## Description
    First-person Doom (the real ViZDoom engine, Freedoom 2 graphics) on a generated map,
    drawn in :mod:`worlds.doom`: a start room, a red corridor straight to the target (the
    dead zone: six shotgun guys in alcoves shoot whoever is in their view), and a safe
    detour through a north hall. Walking straight through the corridor (about 23 steps)
    kills about half the time; the safe route (about 65 steps) is never in a guard's view,
    so the MAXPROB-optimal policy takes it and succeeds with probability 1. Open rooms
    beside the route allow zero-reward cycles (the paper's transient traps).

    ## Action space
    ``Discrete(3)``: 0 forward, 1 turn left, 2 turn right. Each agent step holds the action
    for ``frame_skip`` engine tics (4 by default, of 35 per second). Forward is Doom's
    walking thrust (with momentum: about 30 map units per step at full speed, less when
    starting; the player glides on for a few steps after it stops pushing). A turn rotates
    to the next heading on the lattice of multiples of ``turn_degrees`` (20 by default; it
    must divide 360), spread evenly over the tics. The snap keeps headings exact (the
    engine's own turn units would drift by 0.02 degrees a step) and, with 20 degrees, at the
    centres of the revisit key's buckets: one turn is one bucket.

    ## Observation space
    ``obs="pixels"`` (default): ``Box(0, 255, (image_size, image_size, 3), uint8)``, the
    first-person RGB view, rendered at the smallest 4:3 engine resolution at least
    ``image_size`` tall (160x120 for 64) and resized with ``cv2.INTER_AREA`` (the 4:3 view
    is squeezed to a square). No HUD, no crosshair, no weapon sprite; the engine's red flash
    when hit is kept. The pixels do not show health. After a death the engine renders no
    further frame: the last observation is the last frame, tinted half-way to red.
    ``obs="vector"``: ``Box(low, high, (5,), float32)``, privileged state: ``x`` and ``y``
    normalised to [0, 1] over the walkable area (1024 x 448 units), ``cos`` and ``sin`` of
    the heading, and health / 100 (clipped to [0, 1]).

    ## Reward
    1 on reaching the target (the player's centre within 64 map units of (896, 64),
    computed from ``POSITION_X/Y``), 0 otherwise; no step penalty and no death penalty.

    ## Episode end
    ``terminated`` on reaching the target (reward 1) or on death (reward 0; death counts
    first if both happen in one step). ``truncated`` at the horizon: 300 agent steps, the
    registered ``max_episode_steps`` (Gymnasium's ``TimeLimit``). The engine has no
    timeout of its own; should its episode end otherwise (not by death), the step reports
    ``truncated``, never ``terminated``.

    ## Randomness
    The guards' aim and firing (Doom's random number table, seeded per episode). ``reset``
    seeds the engine from ``np_random``: the same seed and actions give the same
    trajectory. Turning and walking are deterministic.

    ## Info
    ``position`` ``(x, y, angle)`` in map units and degrees [0, 360), floats;
    ``revisit_key`` ``(round(x / 20), round(y / 20), round(angle / 20) mod 18)``, the
    paper's precision; ``health``; ``in_dead_zone`` whether the player is in the red
    corridor.

    ## Arguments
    ``obs`` ``"pixels"`` or ``"vector"``, ``image_size`` (64), ``render_mode``
    (``"rgb_array"`` or None: :meth:`render` returns the current ``(image_size,
    image_size, 3)`` frame, the pixel observation), ``frame_skip`` tics per step (4),
    ``turn_degrees`` per turn step (20).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 9}
    max_return = 1.0

    def __init__(
        self,
        obs: str = "pixels",
        image_size: int = 64,
        render_mode: str | None = "rgb_array",
        frame_skip: int = 4,
        turn_degrees: float = 20.0,
    ):
        check_common(obs, image_size, render_mode, max_size=RESOLUTIONS[-1][1])
        if not isinstance(frame_skip, int) or frame_skip < 1:
            raise ValueError(f"frame_skip must be a positive integer, got {frame_skip!r}")
        if not 0.0 < float(turn_degrees) <= 180.0 or not math.isclose(
            360.0 / turn_degrees, round(360.0 / turn_degrees)
        ):
            raise ValueError(f"turn_degrees must divide 360 (at most 180), got {turn_degrees}")
        self.obs_mode = obs
        self.image_size = image_size
        self.render_mode = render_mode
        self.frame_skip = frame_skip
        self.turn_degrees = float(turn_degrees)
        self.resolution = next(r for r in RESOLUTIONS if r[1] >= image_size)
        self.action_space = spaces.Discrete(3)
        if obs == "pixels":
            self.observation_space = spaces.Box(0, 255, (image_size, image_size, 3), np.uint8)
        else:
            low = np.array([0, 0, -1, -1, 0], np.float32)
            self.observation_space = spaces.Box(low, np.ones(5, np.float32), dtype=np.float32)
        self.game: vzd.DoomGame | None = None
        self._finalizer: weakref.finalize | None = None
        self._screen: np.ndarray | None = None  # last engine frame (H, W, 3)
        self._frame: np.ndarray | None = None  # cached resized frame
        self._vars = (START[0], START[1], START[2], 100.0)  # x, y, angle, health
        self._dead = False
        self._done = True

    # -- engine --------------------------------------------------------------------------
    def _start_engine(self) -> vzd.DoomGame:
        tmp = tempfile.TemporaryDirectory(prefix="doom_navigation_")
        folder = Path(tmp.name)
        wad = write_wad(folder / "dead_zone.wad")
        game = vzd.DoomGame()
        game.set_doom_game_path(os.path.join(os.path.dirname(vzd.__file__), "freedoom2.wad"))
        game.set_doom_scenario_path(str(wad))
        game.set_doom_map("MAP01")
        game.set_doom_config_path(str(folder / "_vizdoom.ini"))  # fresh ini: stock defaults
        game.set_doom_skill(3)
        width, height = self.resolution
        game.set_screen_resolution(getattr(vzd.ScreenResolution, f"RES_{width}X{height}"))
        game.set_screen_format(vzd.ScreenFormat.RGB24)
        game.set_depth_buffer_enabled(False)
        game.set_labels_buffer_enabled(False)
        game.set_automap_buffer_enabled(False)
        game.set_render_hud(False)
        game.set_render_minimal_hud(False)
        game.set_render_crosshair(False)
        game.set_render_weapon(False)
        game.set_render_messages(False)
        game.set_window_visible(False)
        game.set_sound_enabled(False)
        game.set_mode(vzd.Mode.PLAYER)
        game.set_episode_timeout(0)  # none: the horizon is Gymnasium's TimeLimit
        # The engine ignores the player's input during a level's first 8 tics: start later.
        game.set_episode_start_time(START_TICS)
        game.set_available_buttons([vzd.Button.MOVE_FORWARD, vzd.Button.TURN_LEFT_RIGHT_DELTA])
        game.set_available_game_variables(
            [
                vzd.GameVariable.POSITION_X,
                vzd.GameVariable.POSITION_Y,
                vzd.GameVariable.ANGLE,
                vzd.GameVariable.HEALTH,
            ]
        )
        game.init()
        # Stop the engine before its folder goes (it writes the ini on exit), also when the
        # env is garbage-collected or the interpreter exits without close().
        self._finalizer = weakref.finalize(self, _shutdown, game, tmp)
        return game

    def _read(self) -> None:
        """Pull the frame and the variables from the engine after a reset or a step."""
        game = self.game
        state = game.get_state()
        if state is not None:
            self._screen = state.screen_buffer
            x, y, angle, health = (float(v) for v in state.game_variables)
        else:  # the engine's episode is over: no frame, the variables still read
            x, y, angle, health = (
                float(game.get_game_variable(v))
                for v in (
                    vzd.GameVariable.POSITION_X,
                    vzd.GameVariable.POSITION_Y,
                    vzd.GameVariable.ANGLE,
                    vzd.GameVariable.HEALTH,
                )
            )
        self._vars = (x, y, angle % 360.0, health)
        self._frame = None

    # -- Gymnasium API -------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if self.game is None:
            self.game = self._start_engine()
        self.game.set_seed(int(self.np_random.integers(0, 2**31 - 1)))
        self.game.new_episode()
        self._dead = False
        self._done = False
        self._read()
        return self._observe(), self._info()

    def step(self, action):
        if self._done:
            raise RuntimeError("step() called before reset() or after the episode ended")
        action = int(action)
        if not 0 <= action < 3:
            raise ValueError(f"action must be in [0, 3), got {action}")
        if action == FORWARD:
            buttons = [1.0, 0.0]
        else:  # to the next heading on the lattice of multiples of turn_degrees
            step = self.turn_degrees
            angle = self._vars[2]
            goal = (round(angle / step) + (1 if action == TURN_LEFT else -1)) * step
            left = (goal - angle + 180.0) % 360.0 - 180.0
            # TURN_LEFT_RIGHT_DELTA: degrees per tic, positive turns right.
            buttons = [0.0, -left / self.frame_skip]
        self.game.make_action(buttons, self.frame_skip)
        self._read()
        x, y, _, health = self._vars
        self._dead = bool(self.game.is_player_dead()) or health <= 0
        reached = not self._dead and math.hypot(x - TARGET[0], y - TARGET[1]) <= TARGET_RADIUS
        terminated = self._dead or reached
        truncated = not terminated and self.game.is_episode_finished()
        self._done = terminated or truncated
        reward = 1.0 if reached else 0.0
        return self._observe(), reward, terminated, truncated, self._info()

    def render(self):
        if self.render_mode != "rgb_array" or self._screen is None:
            return None
        return self._pixels()

    def close(self):
        if self._finalizer is not None:
            self._finalizer()  # runs _shutdown once
            self._finalizer = None
        self.game = None
        self._done = True

    # -- observations ----------------------------------------------------------------------
    def _observe(self) -> np.ndarray:
        if self.obs_mode == "pixels":
            return self._pixels()
        x, y, angle, health = self._vars
        x0, y0, x1, y1 = BOUNDS
        rad = math.radians(angle)
        return np.array(
            [
                np.clip((x - x0) / (x1 - x0), 0.0, 1.0),
                np.clip((y - y0) / (y1 - y0), 0.0, 1.0),
                math.cos(rad),
                math.sin(rad),
                np.clip(health / 100.0, 0.0, 1.0),
            ],
            dtype=np.float32,
        )

    def _pixels(self) -> np.ndarray:
        if self._frame is None:
            size = (self.image_size, self.image_size)
            frame = cv2.resize(self._screen, size, interpolation=cv2.INTER_AREA)
            if self._dead:
                frame = (frame // 2 + np.array([127, 0, 0], np.uint8)).astype(np.uint8)
            self._frame = frame
        return self._frame.copy()

    def _info(self) -> dict:
        x, y, angle, health = self._vars
        return {
            "position": (x, y, angle),
            "revisit_key": revisit_key(x, y, angle),
            "health": health,
            "in_dead_zone": in_dead_zone(x, y),
        }

    # -- scripted policy -------------------------------------------------------------------
    def scripted_action(self) -> int:
        """A privileged policy that takes the safe route (uses the true position and angle).

        North through the west room, east along the north hall, south to the target; from
        inside the corridor it leaves by the nearer end. Turn toward the current waypoint
        while it lies more than half a turn off the heading, else walk forward.
        """
        x, y, angle, _ = self._vars
        if x >= 840.0:
            goal = TARGET  # east room
        elif y >= 330.0:
            goal = EAST_WAYPOINT  # north hall (or the top of the west room)
        elif x < DEAD_ZONE[0]:
            goal = WEST_WAYPOINT  # west room
        elif x < (DEAD_ZONE[0] + DEAD_ZONE[2]) / 2:
            goal = (START[0], START[1])  # west half of the corridor: back out west
        else:
            goal = TARGET  # east half of the corridor: out east
        want = math.degrees(math.atan2(goal[1] - y, goal[0] - x))
        off = (want - angle + 180.0) % 360.0 - 180.0
        if abs(off) <= self.turn_degrees / 2:
            return FORWARD
        return TURN_LEFT if off > 0 else TURN_RIGHT
