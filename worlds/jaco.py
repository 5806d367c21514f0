"""Jaco grasping of the paper (Section VI-A 4, Fig. 7(d)): grasp the red cube, avoid the wall.

A MuJoCo scene: the Kinova Jaco arm with its three-finger hand, loaded from the MJCF and
meshes that ``dm-control`` ships (``dm_control/third_party/kinova/jaco_arm.xml`` and
``jaco_hand.xml``, read from the installed package; the hand is attached to the arm's
wrist site with :mod:`dm_control.mjcf`), on a table with a gray wall and a red cube.

Each action moves the hand's grip target 0.1 m in a horizontal plane (0.07 m above the
table), the hand always pointing down. Targets lie on the points of a 4 x 7 lattice, and
the joint angles of each point are solved once, by damped least-squares inverse
kinematics (``mj_jacSite`` and ``mj_kinematics``), warm-started from a neighbouring point
in a fixed breadth-first order. Two ways to reach a target (``control``):

``"continuous"`` (default): physics. The arm's nine joints (six arm joints, three fingers)
are position servos (MuJoCo ``position`` actuators; every arm and hand body gravity
compensated with ``gravcomp``; the gains make each joint a critically damped second-order
system of 50 rad/s, since the motors' armature, 4, 2 and 0.1 kg m^2, dominates the
joint-space inertia). A move draws the target's error (Gaussian, 3 mm in ``x`` and ``y``),
solves the inverse kinematics of that point, slides the servos' set-point there over the
first 0.08 s and integrates MuJoCo (``mj_step``, 4 ms steps, ``implicitfast``) for 0.2 s,
contacts on between the arm and hand and the wall and table. The hand ends near, never
exactly on, a lattice point (within about 1 cm); a move that touches the wall stops at the
first contact. The fingers are carried half closed (0.6 rad): open, they would pass 3 mm
from the wall's side over the lattice points beside it, within the target's error; half
closed they clear it by 2 cm. Pictures are rendered at every step.

``"lattice"``: kinematics only. The hand jumps to the target's joint angles, a move into
the wall stops the hand halfway at the wall's face, and every picture is a function of the
discrete state, rendered once per state and then served from a cache.

The workspace, a top view with the robot's base below the map at ``(0, 0)``, facing up
(``+x``, forward); the robot's left is ``+y``, to the left in the map::

    .......   x = 0.6 m                 S  start, (0.3, 0.3)
    .......   x = 0.5 m                 C  the cube, (0.3, -0.3)
    ~~~~~~~   x = 0.4 m  straight line  #  the wall (from the base out to x = 0.34 m)
    S.###.C   x = 0.3 m                 ~  random moves with probability 0.4
    y = 0.3 ... -0.3 m, 0.1 m apart

The short path (8 steps) runs along the straight line, past the wall's end, where a random
move can throw the hand into the wall; the safe path (10 steps) keeps one row further out:
the cliff of Cliff-Walking turned into a wall. The exact success probabilities within the
horizon of 100 steps (from the same map as a grid world, so for ``"lattice"``): 0.634 along
the straight line, 0.9966 for :meth:`JacoGrasp.scripted_action`, 0.9971 for the optimal
policy. Measured for ``"continuous"``: see :class:`JacoGrasp`.

The wall is a box from the base out to ``x = 0.34`` m, ``|y| <= 0.1`` m, 0.12 m high. With
the hand over any free lattice point, or moving between two, the arm and hand are clear of
it (no MuJoCo contact); a move onto a wall point touches it.

Rendering is headless: ``MUJOCO_GL`` is set to ``egl`` unless the user set it. MuJoCo
reads it when it is first imported, so import this module (or set the variable) before
anything else imports ``mujoco``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering, unless the user chose

import mujoco  # noqa: E402  (after MUJOCO_GL)

from worlds.arguments import check_common  # noqa: E402

ACTIONS = ("forward", "back", "left", "right")
FORWARD, BACK, LEFT, RIGHT = 0, 1, 2, 3
CONTROLS = ("continuous", "lattice")
# (d_row, d_col) per action on the map above: row 0 is the far row (x = 0.6 m), column 0
# the robot's left (y = 0.3 m).
MOVES = ((-1, 0), (1, 0), (0, -1), (0, 1))
LAYOUT = (".......", ".......", "~~~~~~~", "S.###.C")
CELL = 0.1  # m between neighbouring cells
X_NEAR, Y_LEFT = 0.3, 0.3  # x of the last map row, y of the first map column
GRIP_Z = 0.07  # height of the grip site above the table while moving
LIFT = 0.12  # how far the hand lifts the grasped cube
CUBE_HALF = 0.03
GRASP_REACH = 0.05  # m, in x and y, from the grip site to the cube's centre for a grasp
WALL_LO, WALL_HI = (0.10, -0.10, 0.0), (0.34, 0.10, 0.12)  # box corners, m
STRAIGHT_X, STRAIGHT_BAND = 0.4, 0.05  # the straight line x = 0.4 m, and its half width
FINGERS_OPEN, FINGERS_CLOSED = 0.25, 1.05  # finger joint angles, rad
# Continuous control carries the fingers half closed: over every free lattice point they
# then clear the wall by 2 cm (open, by 3 mm beside the wall's side).
FINGERS_CARRY = 0.6  # rad
# The fixed camera: in front of the table, above it, facing the robot; the robot's left
# (+y) is on the right of the picture.
CAMERA_POS, CAMERA_XYAXES, CAMERA_FOVY = (0.85, 0.0, 1.45), (0, 1, 0, -0.933, 0, 0.359), 42.0
REVISIT_PRECISION = 0.1  # m, the paper's precision for the Jaco revisit key
# The grip site's orientation: its z axis (the hand's approach direction) points down.
GRIP_MAT = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
# A posture of the arm with the elbow up, the seed of the inverse kinematics.
ELBOW_UP = np.array([3.0, 4.05, 1.37, 6.15, 0.54, 4.43])
# Continuous control: MuJoCo's step, the steps per action, the steps over which the servos'
# set-point slides to the new posture, the servos' natural frequency, the target's error.
TIMESTEP = 0.004  # s
SUBSTEPS = 50  # 0.2 s per action
RAMP = 20  # 0.08 s
SERVO_OMEGA = 50.0  # rad/s
TARGET_NOISE = 0.003  # m, standard deviation in x and in y

Cell = tuple[int, int]  # (row, col) on the map


def cell_xy(row: float, col: float) -> tuple[float, float]:
    """World ``(x, y)`` in metres of the centre of map cell ``(row, col)`` (fractions allowed)."""
    return X_NEAR + CELL * (len(LAYOUT) - 1 - row), Y_LEFT - CELL * col


def revisit_key(x: float, y: float) -> tuple[int, int]:
    """The paper's revisit key of an end-effector position: ``(x, y)`` at 0.1 m."""
    return round(x / REVISIT_PRECISION), round(y / REVISIT_PRECISION)


def in_straight_band(x: float) -> bool:
    """True where the arm is "in a straight line": the grip site within 0.05 m of the
    line ``x = 0.4`` m (the map's ``~`` row)."""
    return abs(x - STRAIGHT_X) <= STRAIGHT_BAND


def _kinova_dir() -> Path:
    import dm_control

    return Path(dm_control.__file__).resolve().parent / "third_party" / "kinova"


def scene_model(image_size: int) -> mujoco.MjModel:
    """The compiled scene: table, wall, cube (a mocap body), arm with hand, fixed camera.

    The offscreen buffer is sized to the image; shadows and multisampling are off. Every
    arm and hand joint has a position servo (see :func:`tune_servos`), every arm and hand
    body is gravity compensated, and the arm and hand collide with the wall and the table
    (and with themselves, as dm-control's model has it); the cube collides with nothing.
    """
    from dm_control import mjcf

    kinova = _kinova_dir()
    arm = mjcf.from_path(str(kinova / "jaco_arm.xml"))
    hand = mjcf.from_path(str(kinova / "jaco_hand.xml"))
    arm.find("site", "wristsite").attach(hand)
    for joint in arm.find_all("joint"):
        arm.actuator.add("position", name=joint.name, joint=joint, kp=1.0)
    root = mjcf.RootElement(model="jaco_grasp")
    root.option.timestep = TIMESTEP
    root.option.integrator = "implicitfast"
    visual = root.visual
    getattr(visual, "global").offwidth = image_size
    getattr(visual, "global").offheight = image_size
    visual.quality.shadowsize = 0
    visual.quality.offsamples = 0
    visual.quality.numslices = 12  # the joint rings: enough for small pictures
    visual.headlight.ambient = (0.45, 0.45, 0.45)
    visual.headlight.diffuse = (0.45, 0.45, 0.45)
    visual.headlight.specular = (0.0, 0.0, 0.0)
    root.asset.add("material", name="table", rgba=(0.55, 0.47, 0.38, 1))
    root.asset.add("material", name="wall", rgba=(0.5, 0.5, 0.52, 1))
    root.asset.add("material", name="cube", rgba=(0.85, 0.08, 0.08, 1))
    world = root.worldbody
    world.add(
        "light",
        pos=(0.4, 0, 2),
        dir=(0, 0, -1),
        directional=True,
        castshadow=False,
        diffuse=(0.4, 0.4, 0.4),
        specular=(0, 0, 0),
    )
    world.add(
        "geom",
        name="table",
        type="box",
        pos=(0.2, 0, -0.01),
        size=(0.9, 0.9, 0.01),
        material="table",
        contype=1,
        conaffinity=1,
    )
    lo, hi = np.array(WALL_LO), np.array(WALL_HI)
    world.add(
        "geom",
        name="wall",
        type="box",
        pos=(lo + hi) / 2,
        size=(hi - lo) / 2,
        material="wall",
        contype=1,
        conaffinity=1,
    )
    cube = world.add("body", name="cube", mocap=True, pos=(0, 0, CUBE_HALF))
    cube.add(
        "geom",
        name="cube",
        type="box",
        size=(CUBE_HALF,) * 3,
        material="cube",
        contype=0,
        conaffinity=0,
    )
    world.add("camera", name="fixed", pos=CAMERA_POS, xyaxes=CAMERA_XYAXES, fovy=CAMERA_FOVY)
    root.attach(arm)
    spec = mujoco.MjSpec.from_string(root.to_xml_string(), assets=root.get_assets())
    for body in spec.bodies:  # dm-control's MJCF schema lacks gravcomp
        if body.name.startswith("jaco_arm/"):
            body.gravcomp = 1.0
    model = spec.compile()
    tune_servos(model, SERVO_OMEGA)
    return model


def tune_servos(model: mujoco.MjModel, omega: float) -> None:
    """Make each joint's position servo a critically damped system of ``omega`` rad/s.

    The gains scale with the joint's armature, which dominates its diagonal of the
    joint-space inertia (4, 2 and 0.1 kg m^2 against at most 0.4 from the links):
    ``kp = armature * omega**2``, ``kv = 2 * armature * omega``.
    """
    for i in range(model.nu):
        dof = model.jnt_dofadr[model.actuator_trnid[i, 0]]
        inertia = model.dof_armature[dof]
        kp, kv = inertia * omega**2, 2.0 * inertia * omega
        model.actuator_gainprm[i, 0] = kp
        model.actuator_biasprm[i, 1:3] = (-kp, -kv)


@dataclass(frozen=True)
class Pose:
    """Everything a picture and an observation depend on.

    Attributes:
        qpos: ``(9,)`` joint angles: six arm joints, then the three fingers.
        cube: ``(3,)`` position of the cube's centre.
        grip: ``(3,)`` position of the hand's grip site (the end effector).
    """

    qpos: np.ndarray
    cube: np.ndarray
    grip: np.ndarray


class JacoScene:
    """The simulator side: model, inverse kinematics, servo physics, wall contacts, renderer.

    ``data`` holds the scene's state (placed by :meth:`set` or integrated by :meth:`move`);
    the inverse kinematics works on scratch data of its own.
    """

    def __init__(self, image_size: int):
        self.image_size = image_size
        self.model = scene_model(image_size)
        self.data = mujoco.MjData(self.model)
        self._ik_data = mujoco.MjData(self.model)
        self.grip_site = self.model.site("jaco_arm/jaco_hand/gripsite").id
        self.cube_mocap = self.model.body("cube").mocapid[0]
        self.wall_geom = self.model.geom("wall").id
        self.camera = self.model.camera("fixed").id
        self._jacp = np.zeros((3, self.model.nv))
        self._jacr = np.zeros((3, self.model.nv))
        self._renderer: mujoco.Renderer | None = None

    def solve_ik(
        self, target: np.ndarray, q_init: np.ndarray, iters: int = 300, tol: float = 1e-7
    ) -> tuple[np.ndarray, float]:
        """Arm joint angles that put the grip site at ``target``, pointing down.

        Damped least squares on the site's 6-D Jacobian, steps capped at 0.2 rad, joint
        limits clipped. Returns the angles and the remaining position error in metres.
        """
        m, d = self.model, self._ik_data
        limited = m.jnt_limited[:6].astype(bool)
        lo, hi = m.jnt_range[:6, 0], m.jnt_range[:6, 1]
        q = np.array(q_init, dtype=np.float64)
        d.qpos[6:] = FINGERS_OPEN
        for _ in range(iters):
            d.qpos[:6] = q
            mujoco.mj_kinematics(m, d)
            mat = d.site_xmat[self.grip_site].reshape(3, 3)
            err = np.concatenate(
                [target - d.site_xpos[self.grip_site], 0.5 * np.cross(mat, GRIP_MAT, axis=0).sum(1)]
            )
            if err @ err < tol**2:
                break
            mujoco.mj_comPos(m, d)
            mujoco.mj_jacSite(m, d, self._jacp, self._jacr, self.grip_site)
            jac = np.vstack([self._jacp[:, :6], self._jacr[:, :6]])
            dq = jac.T @ np.linalg.solve(jac @ jac.T + 0.05**2 * np.eye(6), err)
            q = q + dq * min(1.0, 0.2 / max(np.abs(dq).max(), 1e-12))
            q[limited] = np.clip(q[limited], lo[limited], hi[limited])
        d.qpos[:6] = q
        mujoco.mj_kinematics(m, d)
        return q, float(np.linalg.norm(target - d.site_xpos[self.grip_site]))

    def set(self, q: np.ndarray, fingers: float, cube: np.ndarray) -> np.ndarray:
        """Place the arm, fingers and cube (kinematics only, at rest, the servos holding
        the pose); return the grip position."""
        d = self.data
        d.qpos[:6] = q
        d.qpos[6:] = fingers
        d.qvel[:] = 0.0
        d.ctrl[:] = d.qpos
        d.mocap_pos[self.cube_mocap] = cube
        mujoco.mj_kinematics(self.model, d)
        return d.site_xpos[self.grip_site].copy()

    def reset_physics(self, q: np.ndarray, fingers: float, cube: np.ndarray) -> np.ndarray:
        """Clear the simulation and place the arm at rest; return the grip position."""
        mujoco.mj_resetData(self.model, self.data)
        grip = self.set(q, fingers, cube)
        mujoco.mj_forward(self.model, self.data)
        return grip

    def move(self, q_to: np.ndarray, substeps: int = SUBSTEPS, ramp: int = RAMP) -> bool:
        """Integrate the arm towards the arm posture ``q_to`` (fingers held as they are).

        The servos' set-point slides linearly from where it was to ``q_to`` over ``ramp``
        steps and stays there for the rest of the ``substeps`` MuJoCo steps. Stops at the
        first contact between the wall and anything; returns whether there was one.
        """
        m, d = self.model, self.data
        q_from = d.ctrl[:6].copy()
        touched = False
        for k in range(1, substeps + 1):
            d.ctrl[:6] = q_from + min(1.0, k / ramp) * (q_to - q_from)
            mujoco.mj_step(m, d)  # contacts of the state before the step
            touched = d.ncon > 0 and self._touches_wall()
            if touched:
                break
        mujoco.mj_kinematics(m, d)  # the positions of the state reached
        if not touched:
            mujoco.mj_collision(m, d)
            touched = self._touches_wall()
        return touched

    def _touches_wall(self) -> bool:
        return bool(np.any(self.data.contact.geom[: self.data.ncon] == self.wall_geom))

    def current(self) -> Pose:
        """The scene's pose now (after :meth:`set` or :meth:`move`)."""
        d = self.data
        return Pose(
            d.qpos.copy(), d.mocap_pos[self.cube_mocap].copy(), d.site_xpos[self.grip_site].copy()
        )

    def wall_contacts(self, pose: Pose) -> int:
        """Number of MuJoCo contacts between the arm or hand and the wall in a pose."""
        m, d = self.model, self.data
        d.qpos[:] = pose.qpos
        d.mocap_pos[self.cube_mocap] = pose.cube
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        geoms = d.contact.geom[: d.ncon]
        return int(np.any(geoms == self.wall_geom, axis=1).sum())

    def render(self, pose: Pose | None = None) -> np.ndarray:
        """``(image_size, image_size, 3)`` uint8 picture from the fixed camera of a pose
        (placed first), or of the scene as it is (``None``)."""
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, self.image_size, self.image_size)
        if pose is not None:
            self.data.qpos[:] = pose.qpos
            self.data.mocap_pos[self.cube_mocap] = pose.cube
            mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)
        self._renderer.update_scene(self.data, camera=self.camera)
        return self._renderer.render().copy()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class JacoGrasp(gym.Env):
    """Jaco grasping of the paper (Fig. 7(d)): grasp the red cube without touching the wall.

    ## Description
    A Kinova Jaco arm (dm-control's model and meshes) reaches over a table from its base
    at the origin. Its hand starts above ``(0.3, 0.3)`` m; the red cube lies at
    ``(0.3, -0.3)`` m, on the other side of a gray wall that runs from the base out to
    ``x = 0.34`` m (``|y| <= 0.1`` m, 0.12 m high). The hand's target moves on a 4 x 7
    lattice of 0.1 m cells, ``x`` in 0.3..0.6 m and ``y`` in -0.3..0.3 m, 0.07 m above the
    table, the hand pointing down (see the map in :mod:`worlds.jaco`). The short path
    (8 steps) runs along the straight line ``x = 0.4`` m, past the wall's end, where random
    moves can throw the hand into the wall; the safe path (10 steps) keeps to
    ``x >= 0.5`` m. The cube and the wall are fixed.

    ``control="continuous"`` (default) moves the arm with physics: position servos on the
    joints, integrated by MuJoCo with contacts, reach the inverse kinematics of each new
    target, which carries a 3 mm Gaussian error; the hand's position is continuous.
    ``control="lattice"`` is the kinematic variant: the hand jumps from cell to cell.

    Measured for ``"continuous"`` (AMD EPYC, one core, shared with other jobs): about
    1,100 steps/s with ``obs="vector"`` (783-1,122 over three runs of 1,000 random steps)
    and 390 with 64 x 64 pixels (354-390; a Mesa software render is about 1.6 ms); over
    seeds 0-199, :meth:`scripted_action` grasps within 100 steps in 1.000 of the episodes,
    the straight-line route in 0.585 (0.640 over 1,000 seeds; ``"lattice"`` 0.648, exact
    0.634), and 0.94 of the random-policy episodes end on the wall (``"lattice"`` 0.905).
    ``"lattice"`` serves pictures from a cache: about 17,000 pixel steps/s.

    ## Action space
    ``Discrete(4)``: 0 forward (``+x``, away from the base), 1 back (``-x``), 2 left
    (``+y``, the robot's left), 3 right (``-y``): the hand's target moves 0.1 m. A move
    beyond the lattice leaves the target in place (``"continuous"``: the arm keeps
    servoing to it for the step's 0.2 s). ``"continuous"``: each action lasts 50 MuJoCo
    steps of 4 ms; the servos' set-point slides to the new target's joint angles over the
    first 0.08 s.

    ## Observation space
    ``obs="pixels"`` (default): ``Box(0, 255, (image_size, image_size, 3), uint8)``, an RGB
    picture from a fixed camera in front of the table, facing the robot (``image_size`` 64
    by default). ``obs="vector"``: ``Box(-1, 1, (6,), float32)``, privileged state: the
    grip site's ``(x, y, z)`` and the cube's centre relative to it, in metres.

    ## Reward
    1 on the grasp, 0 otherwise (no step penalty). The grasp is a proximity grasp: after a
    move the grip site lies within 0.05 m of the cube's centre in ``x`` and ``y``; the
    fingers then close and the hand lifts the cube 0.12 m (placed kinematically), which the
    last picture shows.

    ## Episode end
    ``terminated`` on the grasp (reward 1) or on a collision with the wall (reward 0).
    ``"continuous"``: a collision is a MuJoCo contact between the wall and the arm or hand
    during the move's integration, which stops at the first one (the hand at the wall's
    face); only a target on a wall cell (``(0.3, y)`` for ``|y| <= 0.1`` m) makes one.
    ``"lattice"``: a move, chosen or random, into a wall cell stops the hand halfway, at
    the wall's face, in contact with it. ``truncated`` at the horizon (100 steps, the
    registered ``max_episode_steps``).

    ## Randomness
    The arm is "in a straight line" when the grip site lies within 0.05 m of the line
    ``x = 0.4`` m (``"continuous"``; ``"lattice"``: on it, the map's ``~`` row), the
    shortest route from the start to the cube, with the wall's end on one side: from there
    the chosen action is replaced by a uniformly random one (possibly the same) with
    probability ``slip_prob`` (0.4). ``"continuous"`` adds the target's error, drawn at
    every move of the target. The start is the same in every episode
    (``reset(options={"cell": (row, col)})`` starts over another free cell). Random draws
    come only from ``self.np_random``.

    ## Info
    ``position`` the grip site's ``(x, y, z)`` in metres (floats); ``revisit_key`` the
    paper's key at 0.1 m precision: ``"continuous"``
    ``(round((x - x0) / 0.1), round((y - y0) / 0.1))``, the displacement from the
    episode's start ``(x0, y0)``, and ``("hit", *key, action)`` (the key the move started
    from) or ``("grasp", *key)`` at an end; ``"lattice"`` ``(round(x / 0.1),
    round(y / 0.1))`` over a cell, and ``("hit", row, col, action)`` or
    ``("grasp", row, col)`` at an end; ``slipped`` whether this step's action was replaced
    by a random one; ``collided`` whether the hand hit the wall; ``grasped`` whether the
    cube is in the hand.

    ## Arguments
    ``obs`` ``"pixels"`` or ``"vector"``, ``image_size`` (default 64, at least 8),
    ``slip_prob`` (default 0.4), ``render_mode`` (``"rgb_array"`` or ``None``), ``control``
    ``"continuous"`` (default) or ``"lattice"``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}
    max_return = 1.0

    def __init__(
        self,
        obs: str = "pixels",
        image_size: int = 64,
        slip_prob: float = 0.4,
        render_mode: str | None = "rgb_array",
        control: str = "continuous",
    ):
        check_common(obs, image_size, render_mode, slip_prob)
        if control not in CONTROLS:
            raise ValueError(f"control must be 'continuous' or 'lattice', got {control!r}")
        self.obs_mode = obs
        self.image_size = image_size
        self.slip_prob = float(slip_prob)
        self.render_mode = render_mode
        self.control = control
        self.rows, self.cols = len(LAYOUT), len(LAYOUT[0])
        self.start = self._find("S")
        self.goal = self._find("C")
        self.cube_rest = np.array([*cell_xy(*self.goal), CUBE_HALF])
        self.action_space = spaces.Discrete(4)
        if obs == "pixels":
            self.observation_space = spaces.Box(0, 255, (image_size, image_size, 3), np.uint8)
        else:
            self.observation_space = spaces.Box(-1.0, 1.0, (6,), np.float32)
        self.scene = JacoScene(image_size)
        self._cell_q = self._solve_cells()
        self._poses: dict[tuple, Pose] = {}
        self._frames: dict[tuple, np.ndarray] = {}
        self.state: tuple = ("at", *self.start)
        # Continuous control: the target's cell, the posture the servos aim at, the grip's
        # start (x0, y0), and this step's picture once rendered.
        self._target: Cell = self.start
        self._q_ref = self._cell_q[self.start]
        self._origin = np.array(cell_xy(*self.start))
        self._picture: np.ndarray | None = None

    @property
    def continuous(self) -> bool:
        """True for ``control="continuous"`` (physics), False for ``"lattice"``."""
        return self.control == "continuous"

    # -- task ---------------------------------------------------------------------------
    def _find(self, char: str) -> Cell:
        ((row, col),) = [
            (r, c) for r, line in enumerate(LAYOUT) for c, ch in enumerate(line) if ch == char
        ]
        return row, col

    def char(self, cell: Cell) -> str:
        """The map character of a cell; ``"|"`` off the grid."""
        row, col = cell
        if 0 <= row < self.rows and 0 <= col < self.cols:
            return LAYOUT[row][col]
        return "|"

    @property
    def cell(self) -> Cell:
        """The map cell ``(row, col)`` of the hand's target (``"lattice"``: of the hand;
        for a collision, the cell it came from)."""
        if self.continuous:
            return self._target
        return self.state[1], self.state[2]

    @property
    def done(self) -> bool:
        """True once the episode has ended (grasp or collision)."""
        return self.state[0] != "at"

    def in_straight_line(self, cell: Cell) -> bool:
        """True on the lattice's ``~`` row, where ``"lattice"`` moves are random with
        probability ``slip_prob`` (``"continuous"``: :func:`in_straight_band` of the grip)."""
        return self.char(cell) == "~"

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode; ``options={"cell": (row, col)}`` starts the hand over another
        free cell of the map (``.``, ``~`` or ``S``) instead of the start."""
        super().reset(seed=seed)
        start = self._start_cell(options or {})
        self.state = ("at", *start)
        if self.continuous:
            self._target, self._q_ref = start, self._cell_q[start]
            grip = self.scene.reset_physics(self._q_ref, FINGERS_CARRY, self.cube_rest)
            self._origin = grip[:2]
            self._picture = None
        return self._observe(), self._info(slipped=False)

    def _start_cell(self, options: dict) -> Cell:
        unknown = set(options) - {"cell"}
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}; allowed: 'cell'")
        cell = tuple(options.get("cell", self.start))
        integers = len(cell) == 2 and all(isinstance(v, int | np.integer) for v in cell)
        if not integers or self.char(cell) not in ".~S":
            raise ValueError(f"options['cell'] must be a free (row, col) of the map, got {cell}")
        return int(cell[0]), int(cell[1])

    def step(self, action):
        if self.done:
            raise RuntimeError("step() called after the episode ended; call reset()")
        action = int(action)
        if not 0 <= action < 4:
            raise ValueError(f"action must be in [0, 4), got {action}")
        if self.continuous:
            random_here = in_straight_band(float(self._grip()[0]))
        else:
            random_here = self.in_straight_line(self.cell)
        effective, slipped = action, False
        if random_here and self.np_random.random() < self.slip_prob:
            effective, slipped = int(self.np_random.integers(4)), True
        reward = self._move_physics(effective) if self.continuous else self._move_cell(effective)
        return self._observe(), reward, self.done, False, self._info(slipped)

    def _move_cell(self, effective: int) -> float:
        """``"lattice"``: the hand jumps to the next cell, or stops at the wall."""
        d_row, d_col = MOVES[effective]
        target = (self.cell[0] + d_row, self.cell[1] + d_col)
        reward, char = 0.0, self.char(target)
        if char == "#":
            self.state = ("hit", *self.cell, effective)
        elif char == "C":
            self.state, reward = ("grasp", *target), 1.0
        elif char != "|":
            self.state = ("at", *target)
        return reward

    def _move_physics(self, effective: int) -> float:
        """``"continuous"``: move the target, integrate the arm there, judge the result."""
        start_key = self.state_key()
        d_row, d_col = MOVES[effective]
        target = (self._target[0] + d_row, self._target[1] + d_col)
        if self.char(target) != "|":  # beyond the lattice the target stays
            self._target, self._q_ref = target, self._aim(target)
        self.state, self._picture = ("at", *self._target), None
        if self.scene.move(self._q_ref):
            self.state = ("hit", *start_key, effective)
            return 0.0
        grip = self._grip()
        if np.all(np.abs(grip[:2] - self.cube_rest[:2]) <= GRASP_REACH):
            self.state = ("grasp", *self.state_key())
            self._lift(grip)
            return 1.0
        return 0.0

    def _aim(self, target: Cell) -> np.ndarray:
        """Arm joint angles for a target cell's point plus the target's random error."""
        xy = np.array(cell_xy(*target)) + self.np_random.normal(0.0, TARGET_NOISE, 2)
        q, _ = self.scene.solve_ik(
            np.array([*xy, GRIP_Z]), self._cell_q.get(target, self._q_ref), iters=100
        )
        return q

    def _lift(self, grip: np.ndarray) -> None:
        """Close the fingers on the cube and lift both (placed kinematically)."""
        x, y = float(grip[0]), float(grip[1])
        q, _ = self.scene.solve_ik(np.array([x, y, GRIP_Z + LIFT]), self._q_ref)
        self.scene.set(q, FINGERS_CLOSED, np.array([x, y, CUBE_HALF + LIFT]))

    def scripted_action(self) -> int:
        """A privileged policy that takes the safe path: out to ``x = 0.5`` m, across
        to the cube's column, then back onto the cube (10 steps without random moves),
        planned by the target's cell. With ``"lattice"`` it grasps the cube within 100
        steps with probability 0.9966."""
        row, col = self.cell
        if col == self.goal[1]:
            return BACK
        if row > 1:  # x < 0.5 m: leave the straight line outwards
            return FORWARD
        return RIGHT if col < self.goal[1] else LEFT

    def state_key(self) -> tuple:
        """The revisit key of the current state: the paper's ``revisit_key`` of the grip
        position (0.1 m; ``"continuous"``: of its displacement from the start) while the
        hand moves; the end state itself for a collision or a grasp, whose poses lie
        between cells or above one and would otherwise share a cell's key."""
        if self.state[0] != "at":
            return self.state
        x, y, _ = (float(v) for v in self._grip())
        if self.continuous:
            return revisit_key(x - float(self._origin[0]), y - float(self._origin[1]))
        return revisit_key(x, y)

    def _grip(self) -> np.ndarray:
        """The grip site's position now."""
        if self.continuous:
            return self.scene.data.site_xpos[self.scene.grip_site].copy()
        return self.pose(self.state).grip

    def _info(self, slipped: bool) -> dict:
        x, y, z = (float(v) for v in self._grip())
        return {
            "position": (x, y, z),
            "revisit_key": self.state_key(),
            "slipped": slipped,
            "collided": self.state[0] == "hit",
            "grasped": self.state[0] == "grasp",
        }

    def _observe(self) -> np.ndarray:
        if self.obs_mode == "vector":
            pose = self.scene.current() if self.continuous else self.pose(self.state)
            return np.concatenate([pose.grip, pose.cube - pose.grip]).astype(np.float32)
        return self.frame()

    def render(self):
        if self.render_mode == "rgb_array":
            return self.frame()
        return None

    def close(self):
        self.scene.close()
        self._frames.clear()
        self._picture = None

    # -- poses and pictures -------------------------------------------------------------
    def _solve_cells(self) -> dict[Cell, np.ndarray]:
        """Joint angles of every free cell, breadth-first from the start cell."""
        start_xyz = np.array([*cell_xy(*self.start), GRIP_Z])
        q, err = self.scene.solve_ik(start_xyz, ELBOW_UP)
        solved, frontier = {self.start: q}, [self.start]
        while frontier:
            cell = frontier.pop(0)
            for d_row, d_col in MOVES:
                nxt = (cell[0] + d_row, cell[1] + d_col)
                if nxt in solved or self.char(nxt) in "#|":
                    continue
                solved[nxt], e = self.scene.solve_ik(
                    np.array([*cell_xy(*nxt), GRIP_Z]), solved[cell]
                )
                err = max(err, e)
                frontier.append(nxt)
        if err > 1e-4:
            raise RuntimeError(f"inverse kinematics missed a cell by {err:.4f} m")
        return solved

    def pose(self, state: tuple) -> Pose:
        """``"lattice"``: the pose of a state: ``("at", row, col)``, ``("hit", row, col,
        action)`` (the hand stopped halfway into the wall cell, at its face) or
        ``("grasp", row, col)``. (``"continuous"``: ``env.scene.current()``.)"""
        if self.continuous:
            raise ValueError("pose(state) is for control='lattice'; use env.scene.current()")
        pose = self._poses.get(state)
        if pose is None:
            pose = self._make_pose(state)
            self._poses[state] = pose
        return pose

    def _make_pose(self, state: tuple) -> Pose:
        kind, row, col = state[:3]
        q = self._cell_q[(row, col)]
        fingers, cube = FINGERS_OPEN, self.cube_rest
        if kind == "hit":
            d_row, d_col = MOVES[state[3]]
            x, y = cell_xy(row + 0.5 * d_row, col + 0.5 * d_col)
            q, _ = self.scene.solve_ik(np.array([x, y, GRIP_Z]), q)
        elif kind == "grasp":
            x, y = cell_xy(row, col)
            q, _ = self.scene.solve_ik(np.array([x, y, GRIP_Z + LIFT]), q)
            fingers = FINGERS_CLOSED
            cube = self.cube_rest + np.array([0.0, 0.0, LIFT])
        grip = self.scene.set(q, fingers, cube)
        return Pose(np.concatenate([q, [fingers] * 3]), cube.copy(), grip)

    def frame(self, state: tuple | None = None) -> np.ndarray:
        """The picture of a state (default: the current one; ``"continuous"``: only the
        current one, rendered once per step), a fresh copy, so a caller may keep or
        modify it."""
        if self.continuous:
            if state is not None and state != self.state:
                raise ValueError("control='continuous' renders only the current state")
            if self._picture is None:
                self._picture = self.scene.render()
            return self._picture.copy()
        state = self.state if state is None else state
        frame = self._frames.get(state)
        if frame is None:
            frame = self.scene.render(self.pose(state))
            self._frames[state] = frame
        return frame.copy()
