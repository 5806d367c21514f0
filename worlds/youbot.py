"""YouBot covering of the paper (Section VI-A 5, Fig. 7(e)): cover a room's six floor cells.

A MuJoCo scene written here as MJCF: a square room (3 m x 3 m inside) with four walls of
different colours, a floor of 3 x 2 checkered cells, and a youBot-like base built from
primitives (a box base with an orange top plate, an arm socket at the front, four wheels).
No youBot model exists in MuJoCo Menagerie or anywhere reachable here, so the robot is
only a look-alike.

The drive is kinematic: an action changes the pose on an exact lattice (turns of 45
degrees, forward steps of 0.25 m) and MuJoCo only places the bodies (``mj_forward`` on
the new ``qpos``) and renders. Collisions with the walls are decided geometrically on a
bounding circle of the base (radius 0.3 m), so a turn never collides and a forward step
either completes or is blocked. The simulator side (:class:`YoubotScene`: MJCF, pose,
camera, renderer) is kept apart from the task (:class:`YoubotCover`: cells, reward, end).

Coordinates: metres, origin at the room centre, ``x`` to the right and ``y`` up in the
overhead picture; heading in degrees counter-clockwise from ``+x``. Cell ``i`` is
``row * 3 + col`` with ``col`` 0..2 left to right (``x`` boundaries -0.5 and 0.5) and
``row`` 0 for ``y < 0``, 1 for ``y >= 0``.

Rendering is headless: ``MUJOCO_GL`` is set to ``egl`` unless the user set it. MuJoCo
reads it when it is first imported, so import this module (or set the variable) before
anything else imports ``mujoco``.
"""

from __future__ import annotations

import math
import os

import gymnasium as gym
import numpy as np
from gymnasium import spaces

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering, unless the user chose

import mujoco  # noqa: E402  (after MUJOCO_GL)

from worlds.arguments import check_common  # noqa: E402

ACTIONS = ("turn left", "turn right", "forward")
TURN_LEFT, TURN_RIGHT, FORWARD = 0, 1, 2

HALF_ROOM = 1.5  # the room's inside is [-1.5, 1.5] x [-1.5, 1.5] m
COLS, ROWS = 3, 2
NUM_CELLS = COLS * ROWS
CELL_W, CELL_H = 2 * HALF_ROOM / COLS, 2 * HALF_ROOM / ROWS  # 1.0 m x 1.5 m
ROBOT_RADIUS = 0.3  # bounding circle of the base, for wall collisions
LIMIT = HALF_ROOM - ROBOT_RADIUS  # the centre stays in [-1.2, 1.2]^2
STEP = 0.25  # forward step, m
DIAG = STEP / math.sqrt(2.0)  # per-axis length of a diagonal step
TURN_DEG = 45  # turn step, degrees
NUM_HEADINGS = 360 // TURN_DEG
# Unit moves per heading index h (heading 45 * h degrees): axis moves for even h count
# in the STEP lattice, diagonal ones (odd h) in the DIAG lattice.
MOVES = ((1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1))
START = (-1.0, -0.75)  # centre of cell 0 (bottom left)
START_NOISE = 0.1  # uniform +- m on x and y at reset
COLLISION_PENALTY = 0.1
TOUR = (0, 1, 2, 5, 4, 3)  # boustrophedon order of the scripted policy
CAMERAS = ("overhead", "onboard")


def cell_of(x: float, y: float) -> int:
    """Index ``row * 3 + col`` of the floor cell under the point ``(x, y)``."""
    col = min(COLS - 1, max(0, int(math.floor((x + HALF_ROOM) / CELL_W))))
    row = 0 if y < 0.0 else 1
    return row * COLS + col


def cell_bounds(cell: int) -> tuple[float, float, float, float]:
    """``(x_min, x_max, y_min, y_max)`` of a floor cell."""
    row, col = divmod(cell, COLS)
    x0, y0 = -HALF_ROOM + col * CELL_W, -HALF_ROOM + row * CELL_H
    return x0, x0 + CELL_W, y0, y0 + CELL_H


def revisit_key(x: float, y: float, heading: float, covered: int = 0) -> tuple[int, int, int, int]:
    """The state's revisit key: position at 0.1 m and heading at 10 degrees (the paper's
    precision), with ``covered``, the bit mask of the cells covered so far (cell i is bit
    i), because the same pose with more cells covered is another state."""
    return round(x / 0.1), round(y / 0.1), round(heading / 10.0) % 36, int(covered)


def scene_xml(image_size: int) -> str:
    """MJCF of the room and the robot; the offscreen buffer is sized to the image."""
    h, t, wall_h = HALF_ROOM, 0.05, 0.5  # wall half-thickness and height
    tiles = []
    for cell in range(NUM_CELLS):
        x0, x1, y0, y1 = cell_bounds(cell)
        shade = "tile_a" if sum(divmod(cell, COLS)) % 2 == 0 else "tile_b"
        tiles.append(
            f'<geom name="cell{cell}" type="box" material="{shade}" '
            f'pos="{(x0 + x1) / 2} {(y0 + y1) / 2} -0.005" '
            f'size="{CELL_W / 2} {CELL_H / 2} 0.005"/>'
        )
    walls = [
        ("north", f"0 {h + t} {wall_h / 2}", f"{h + 2 * t} {t} {wall_h / 2}"),
        ("south", f"0 {-h - t} {wall_h / 2}", f"{h + 2 * t} {t} {wall_h / 2}"),
        ("east", f"{h + t} 0 {wall_h / 2}", f"{t} {h} {wall_h / 2}"),
        ("west", f"{-h - t} 0 {wall_h / 2}", f"{t} {h} {wall_h / 2}"),
    ]
    wall_xml = "\n      ".join(
        f'<geom name="wall_{n}" type="box" material="wall_{n}" pos="{p}" size="{s}"/>'
        for n, p, s in walls
    )
    wheels = "\n        ".join(
        f'<geom name="wheel{i}" type="cylinder" material="wheel" pos="{wx} {wy} 0.05" '
        f'euler="90 0 0" size="0.05 0.03"/>'
        for i, (wx, wy) in enumerate([(0.16, 0.18), (0.16, -0.18), (-0.16, 0.18), (-0.16, -0.18)])
    )
    return f"""
<mujoco model="youbot_cover">
  <option timestep="0.01"><flag contact="disable" gravity="disable"/></option>
  <visual>
    <global offwidth="{image_size}" offheight="{image_size}"/>
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.3 0.3 0.3" specular="0 0 0"/>
  </visual>
  <asset>
    <material name="tile_a" rgba="0.86 0.84 0.78 1"/>
    <material name="tile_b" rgba="0.68 0.70 0.74 1"/>
    <material name="wall_north" rgba="0.25 0.35 0.65 1"/>
    <material name="wall_south" rgba="0.55 0.30 0.20 1"/>
    <material name="wall_east" rgba="0.25 0.50 0.30 1"/>
    <material name="wall_west" rgba="0.50 0.25 0.50 1"/>
    <material name="base" rgba="0.15 0.15 0.17 1"/>
    <material name="plate" rgba="1.0 0.50 0.05 1"/>
    <material name="socket" rgba="0.95 0.95 0.95 1"/>
    <material name="wheel" rgba="0.05 0.05 0.05 1"/>
  </asset>
  <worldbody>
    <light name="sun" directional="true" pos="0 0 3" dir="0.2 0.3 -1" castshadow="false"
           diffuse="0.45 0.45 0.45" specular="0 0 0"/>
    <camera name="overhead" pos="0 0 3" xyaxes="1 0 0 0 1 0" projection="orthographic"
            fovy="{2 * (h + 2 * t)}"/>
    {"".join(tiles)}
    {wall_xml}
    <body name="base" pos="0 0 0">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <joint name="yaw" type="hinge" axis="0 0 1"/>
      <geom name="chassis" type="box" material="base" pos="0 0 0.1" size="0.24 0.15 0.05"/>
      <geom name="plate" type="box" material="plate" pos="-0.04 0 0.155" size="0.18 0.13 0.006"/>
      <geom name="socket" type="cylinder" material="socket" pos="0.17 0 0.17" size="0.06 0.02"/>
      {wheels}
      <camera name="onboard" pos="0.25 0 0.25" xyaxes="0 -1 0 0.26 0 0.97" fovy="80"/>
    </body>
  </worldbody>
</mujoco>
"""


class YoubotScene:
    """The MuJoCo side: model, pose and an offscreen renderer (created on first render).

    Args:
        image_size: side of the square RGB picture.
        camera: ``"overhead"`` (orthographic, the whole room) or ``"onboard"`` (on the
            robot's front, looking ahead).
    """

    def __init__(self, image_size: int = 64, camera: str = "overhead"):
        self.model = mujoco.MjModel.from_xml_string(scene_xml(image_size))
        self.data = mujoco.MjData(self.model)
        self.image_size = image_size
        self.camera = camera
        self._renderer: mujoco.Renderer | None = None

    def set_pose(self, x: float, y: float, heading_deg: float) -> None:
        """Place the base (no dynamics: joint positions, then forward kinematics)."""
        self.data.qpos[:] = (x, y, math.radians(heading_deg))
        mujoco.mj_forward(self.model, self.data)

    def render(self) -> np.ndarray:
        """``(image_size, image_size, 3)`` uint8 RGB picture of the current pose."""
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, self.image_size, self.image_size)
        self._renderer.update_scene(self.data, camera=self.camera)
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class YoubotCover(gym.Env):
    """YouBot covering (paper Fig. 7(e)): visit all six floor cells without hitting walls.

    ## Description
    A 3 m x 3 m room split into 3 x 2 floor cells (1.0 m x 1.5 m each, checkered), with a
    youBot-like base (a 0.48 m x 0.30 m box on four wheels, 0.42 m across the wheels, with
    an orange top plate and a white arm socket at the front).
    The drive is kinematic: a turn rotates the base by 45 degrees in place, a forward
    move advances it 0.25 m along its heading (diagonal headings included). Poses lie on
    an exact lattice, so returning to a pose reproduces it bit for bit. The start is cell 0
    (bottom left). A tour covering every cell takes about 20 steps (the scripted policy
    needs 18-25), a tenth of the 200-step horizon, as in the paper.

    ## Action space
    ``Discrete(3)``: 0 turn left (+45 degrees, counter-clockwise), 1 turn right
    (-45 degrees), 2 forward (0.25 m). A forward move that would bring the base's bounding
    circle (radius 0.3 m) into a wall is blocked: the pose stays and the step costs 0.1.

    ## Observation space
    ``obs="pixels"`` (default): ``Box(0, 255, (image_size, image_size, 4), uint8)``: the
    RGB picture plus a fourth channel filled with ``round(255 * covered / 6)``, the number
    of cells covered (the paper's sum-of-rewards channel, added because the picture does
    not show which cells were visited). ``camera="overhead"`` (default) is an orthographic
    top view of the whole room (image up is ``+y``, the north wall is blue);
    ``camera="onboard"`` looks ahead from the robot's front (80 degrees field of view).
    ``obs="vector"``: ``Box(-1, 1, (10,), float32)``, privileged state: ``x / 1.5``,
    ``y / 1.5``, ``cos``, ``sin`` of the heading, and the six 0/1 covered flags.

    ## Reward
    +1 the first time a step ends with the base's centre in a cell; the start cell counts
    too, on the first step (every action keeps the base in it), so the maximum return is
    6.0. -0.1 for each blocked forward move. Both can add up in one step. No step penalty.

    ## Episode end
    ``terminated`` when all six cells are covered; ``truncated`` at the horizon (200 steps,
    the registered ``max_episode_steps``, applied by Gymnasium's ``TimeLimit``). Stepping
    after ``terminated`` raises ``RuntimeError``.

    ## Randomness
    At reset only (the drive is deterministic): the start position is the centre of cell 0,
    ``(-1.0, -0.75)``, plus uniform noise of +-0.1 m on each axis, and the heading is one of
    the eight multiples of 45 degrees, uniformly. Only ``self.np_random`` is used.

    ## Info
    ``position`` ``(x, y, heading)`` floats, metres and degrees in ``[0, 360)``;
    ``revisit_key`` ``(round(x / 0.1), round(y / 0.1), round(heading / 10) % 36, mask)``,
    the paper's precision (0.1 m, 10 degrees) and the bit mask of the covered cells (cell i
    is bit i; like Gathering's item flags); ``cell`` the index of the cell under the base;
    ``cells_covered`` (int); ``collisions`` blocked moves so far this episode (int).

    ## Arguments
    ``obs`` ``"pixels"`` or ``"vector"``; ``image_size`` (64; at least 16); ``camera``
    ``"overhead"`` or ``"onboard"``; ``render_mode`` ``"rgb_array"`` (``render()`` returns
    the RGB picture, 3 channels, whatever ``obs`` is) or ``None``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 8}
    max_return = 6.0

    def __init__(
        self,
        obs: str = "pixels",
        image_size: int = 64,
        camera: str = "overhead",
        render_mode: str | None = "rgb_array",
    ):
        check_common(obs, image_size, render_mode, min_size=16)
        if camera not in CAMERAS:
            raise ValueError(f"camera must be one of {CAMERAS}, got '{camera}'")
        self.obs_mode = obs
        self.image_size = image_size
        self.camera = camera
        self.render_mode = render_mode
        self.scene = YoubotScene(image_size, camera)
        self.action_space = spaces.Discrete(len(ACTIONS))
        if obs == "pixels":
            self.observation_space = spaces.Box(0, 255, (image_size, image_size, 4), np.uint8)
        else:
            low = np.array([-1.0] * 4 + [0.0] * NUM_CELLS, np.float32)
            self.observation_space = spaces.Box(low, np.ones_like(low), dtype=np.float32)
        # Pose: start point plus integer counts of axis and diagonal steps per axis.
        self._origin = START
        self._lattice = [0, 0, 0, 0]  # (axis x, diagonal x, axis y, diagonal y)
        self._heading = 0  # index into MOVES; heading = 45 * index degrees
        self.covered = np.zeros(NUM_CELLS, bool)
        self.collisions = 0
        self._frame: np.ndarray | None = None
        self._placed = False

    # -- pose ----------------------------------------------------------------------------
    def _xy(self, lattice) -> tuple[float, float]:
        ax, dx, ay, dy = lattice
        return self._origin[0] + STEP * ax + DIAG * dx, self._origin[1] + STEP * ay + DIAG * dy

    @property
    def pose(self) -> tuple[float, float, float]:
        """``(x, y, heading)``: metres and degrees in ``[0, 360)``."""
        x, y = self._xy(self._lattice)
        return x, y, float(TURN_DEG * self._heading)

    def _ahead(self) -> list[int]:
        """The lattice point one forward step ahead."""
        mx, my = MOVES[self._heading]
        ax, dx, ay, dy = self._lattice
        if self._heading % 2 == 0:
            return [ax + mx, dx, ay + my, dy]
        return [ax, dx + mx, ay, dy + my]

    @staticmethod
    def _free(x: float, y: float) -> bool:
        return abs(x) <= LIMIT + 1e-9 and abs(y) <= LIMIT + 1e-9

    # -- Gymnasium API -------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        noise = self.np_random.uniform(-START_NOISE, START_NOISE, size=2)
        self._origin = (START[0] + float(noise[0]), START[1] + float(noise[1]))
        self._lattice = [0, 0, 0, 0]
        self._heading = int(self.np_random.integers(NUM_HEADINGS))
        self.covered = np.zeros(NUM_CELLS, bool)
        self.collisions = 0
        self._moved()
        return self._observe(), self._info()

    def step(self, action):
        if self.covered.all():
            raise RuntimeError("step() called after the episode ended; call reset()")
        action = int(action)
        if not 0 <= action < len(ACTIONS):
            raise ValueError(f"action must be in [0, {len(ACTIONS)}), got {action}")
        reward = 0.0
        if action == TURN_LEFT:
            self._heading = (self._heading + 1) % NUM_HEADINGS
        elif action == TURN_RIGHT:
            self._heading = (self._heading - 1) % NUM_HEADINGS
        else:
            ahead = self._ahead()
            if self._free(*self._xy(ahead)):
                self._lattice = ahead
            else:
                reward -= COLLISION_PENALTY
                self.collisions += 1
        cell = cell_of(*self._xy(self._lattice))
        if not self.covered[cell]:
            self.covered[cell] = True
            reward += 1.0
        self._moved()
        terminated = bool(self.covered.all())
        return self._observe(), reward, terminated, False, self._info()

    def render(self):
        if self.render_mode == "rgb_array":
            return self._rgb().copy()
        return None

    def close(self):
        self.scene.close()
        self._frame = None

    # -- observations --------------------------------------------------------------------
    def _moved(self) -> None:
        self._frame = None
        self._placed = False

    def _rgb(self) -> np.ndarray:
        """The RGB picture of the current pose (rendered once per pose)."""
        if self._frame is None:
            if not self._placed:
                self.scene.set_pose(*self.pose)
                self._placed = True
            self._frame = self.scene.render()
        return self._frame

    def _observe(self) -> np.ndarray:
        count = int(self.covered.sum())
        if self.obs_mode == "vector":
            x, y, heading = self.pose
            rad = math.radians(heading)
            head = [x / HALF_ROOM, y / HALF_ROOM, math.cos(rad), math.sin(rad)]
            return np.array(head + self.covered.tolist(), np.float32)
        obs = np.empty((self.image_size, self.image_size, 4), np.uint8)
        obs[..., :3] = self._rgb()
        obs[..., 3] = round(255 * count / NUM_CELLS)
        return obs

    @property
    def covered_mask(self) -> int:
        """The covered cells as a bit mask (cell i is bit i)."""
        return sum(1 << i for i, done in enumerate(self.covered) if done)

    def _info(self) -> dict:
        x, y, heading = self.pose
        return {
            "position": (x, y, heading),
            "revisit_key": revisit_key(x, y, heading, self.covered_mask),
            "cell": cell_of(x, y),
            "cells_covered": int(self.covered.sum()),
            "collisions": self.collisions,
        }

    # -- privileged scripted policy ------------------------------------------------------
    def scripted_action(self) -> int:
        """A waypoint tour of the cells in boustrophedon order (0, 1, 2, 5, 4, 3).

        Privileged: it reads the pose and the covered flags. The waypoint is the point
        nearest the robot of the next uncovered cell (other than the current one), shrunk
        by 0.1 m and kept 0.3 m off the walls' limit; the robot turns (the shorter way)
        to the 45-degree heading closest to the waypoint's bearing, then moves forward.
        A forward move that would be blocked is replaced by a left turn.
        """
        x, y, _ = self.pose
        here = cell_of(x, y)
        todo = [c for c in TOUR if not self.covered[c] and c != here]
        if not todo:
            return TURN_LEFT  # only the current cell is left: any action covers it
        x0, x1, y0, y1 = cell_bounds(todo[0])
        inner, wall = 0.1, LIMIT - 0.3
        tx = min(max(x, max(x0 + inner, -wall)), min(x1 - inner, wall))
        ty = min(max(y, max(y0 + inner, -wall)), min(y1 - inner, wall))
        bearing = math.degrees(math.atan2(ty - y, tx - x))
        want = round(bearing / TURN_DEG) % NUM_HEADINGS
        diff = (want - self._heading) % NUM_HEADINGS
        if diff == 0:
            return FORWARD if self._free(*self._xy(self._ahead())) else TURN_LEFT
        return TURN_LEFT if diff <= NUM_HEADINGS // 2 else TURN_RIGHT
