"""Grid worlds of the paper (Section VI-A): Cliff-Walking and Gathering, with exact models.

Layouts are data: an ASCII map, one character per cell.

========  ===================================================================
``S``     start cell (exactly one)
``G``     goal: reward 1 on entering, episode ends (Cliff-Walking)
``I``     item: reward 1 the first time it is entered, then it is gone
``X``     cliff / dead cell: entering it ends the episode with reward 0
``~``     slip cell: from here the intended action is replaced by a uniformly
          random one with probability ``slip_prob`` (0.4)
``#``     wall: moving into it (or off the map) leaves the agent in place
``.``     floor
========  ===================================================================

Rows are separated by newlines; on a command line ``/`` (or a literal ``\\n``) also
separates rows, e.g. ``--set env.layout='#S..G#/#XXXX#'``. Coordinates are ``x`` = column
and ``y`` = row, with row 0 at the top.

A state is the tuple ``(x, y, f_1, ..., f_n)`` with one 0/1 flag per item (collected or
not); Cliff-Walking has no items, so its state is ``(x, y)``. The state is the
``revisit_key`` the environments report, and the key of the exact model.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path

import cv2
import gymnasium as gym
import numpy as np
from gymnasium import spaces

from worlds.arguments import check_common

LEGEND = {
    "S": "start",
    "G": "goal",
    "I": "item",
    "X": "cliff/dead",
    "~": "slip",
    "#": "wall",
    ".": "floor",
}
ACTIONS = ("down", "up", "left", "right")
# (dx, dy) per action, in the paper's order {down, up, left, right}.
MOVES = np.array([(0, 1), (0, -1), (-1, 0), (1, 0)], dtype=np.int64)
CELL_COLORS = {
    ".": (235, 235, 235),
    "S": (235, 235, 235),
    "G": (235, 235, 235),
    "I": (235, 235, 235),
    "~": (165, 165, 175),
    "X": (200, 40, 40),
    "#": (40, 40, 40),
}
LAYOUT_DIR = Path(__file__).resolve().parent / "layouts"

State = tuple[int, ...]


def _layout_text(layout: str | Path) -> str:
    """Map text from a layout argument: the text itself, ``/``-separated rows, or a file."""
    text = str(layout).replace("\\n", "\n")
    if "\n" not in text:
        path = Path(text)
        if path.is_file():
            try:
                text = path.read_text()
            except OSError as err:
                raise ValueError(f"cannot read layout file '{text}': {err.strerror}") from None
        elif path.suffix in (".txt", ".map", ".layout"):
            raise ValueError(f"cannot read layout file '{text}': No such file")
        elif "/" in text:
            text = text.replace("/", "\n")
        elif not set(text) <= set(LEGEND):
            raise ValueError(f"layout '{text}' is neither a map nor a readable file")
    return text


def parse_layout(layout: str | Path) -> list[str]:
    """Turn a layout (map text, or a path to a file holding one) into rows of characters.

    Args:
        layout: the ASCII map itself (rows separated by newlines, ``/`` or a literal
            ``\\n``), or a path to a text file holding one.

    Returns:
        The rows, all of the same length.

    Raises:
        ValueError: unknown characters, ragged rows, no start or several starts, or a
            map without any reward (no ``G`` and no ``I``).
    """
    text = _layout_text(layout)
    rows = [row.strip() for row in text.strip().splitlines() if row.strip()]
    if not rows:
        raise ValueError("empty layout")
    for row in rows:
        bad = sorted(set(row) - set(LEGEND))
        if bad:
            legend = ", ".join(f"'{k}' {v}" for k, v in LEGEND.items())
            raise ValueError(f"unknown layout character(s) {bad}; legend: {legend}")
    if len({len(row) for row in rows}) != 1:
        raise ValueError(f"layout rows differ in length: {[len(r) for r in rows]}")
    starts = sum(row.count("S") for row in rows)
    if starts != 1:
        raise ValueError(f"layout needs exactly one start 'S', found {starts}")
    if not any("G" in row or "I" in row for row in rows):
        raise ValueError("layout has no reward: add a goal 'G' or items 'I'")
    return rows


def default_layout(name: str) -> str:
    """The map text of a shipped layout (``cliff`` or ``gathering``)."""
    return (LAYOUT_DIR / f"{name}.txt").read_text()


@dataclass(frozen=True)
class GridModel:
    """Exact tabular model of a grid world.

    Attributes:
        states: every state ``(x, y, flags...)``; index ``i`` in the arrays below.
        index: state -> index.
        P: ``(S, A, S)`` transition probabilities ``P[s, a, s']`` (rows of terminal
            states are all zero: nothing follows a terminal state).
        R: ``(S, A, S)`` reward of each transition.
        terminal: ``(S,)`` True where the episode ends on arrival.
        start: index of the start state.
    """

    states: tuple[State, ...]
    index: dict[State, int]
    P: np.ndarray
    R: np.ndarray
    terminal: np.ndarray
    start: int

    @property
    def num_states(self) -> int:
        return len(self.states)

    @property
    def num_actions(self) -> int:
        return self.P.shape[1]

    @property
    def expected_reward(self) -> np.ndarray:
        """``(S, A)`` expected reward of taking ``a`` in ``s``."""
        return np.einsum("sat,sat->sa", self.P, self.R)


class GridWorld(gym.Env):
    """Shared machinery of the grid worlds; see :class:`CliffWalking` and :class:`Gathering`."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 8}
    default_layout_name = "cliff"

    def __init__(
        self,
        layout: str | Path | None = None,
        obs: str = "vector",
        image_size: int = 64,
        slip_prob: float = 0.4,
        render_mode: str | None = "rgb_array",
    ):
        check_common(obs, image_size, render_mode, slip_prob)
        self.rows = parse_layout(
            layout if layout is not None else default_layout(self.default_layout_name)
        )
        self.height, self.width = len(self.rows), len(self.rows[0])
        self.grid = np.array([list(row) for row in self.rows])  # (H, W) characters
        self.obs_mode = obs
        self.image_size = image_size
        self.slip_prob = float(slip_prob)
        self.render_mode = render_mode
        self.items = [(x, y) for y, x in zip(*np.nonzero(self.grid == "I"), strict=True)]
        self.item_at = {pos: i for i, pos in enumerate(self.items)}
        (sy,), (sx,) = np.nonzero(self.grid == "S")
        self.start_state: State = (int(sx), int(sy)) + (0,) * len(self.items)
        self.action_space = spaces.Discrete(4)
        if obs == "vector":
            high = np.array([self.width - 1, self.height - 1] + [1] * len(self.items), np.float32)
            high = np.maximum(high, 1.0)
            self.observation_space = spaces.Box(np.zeros_like(high), high, dtype=np.float32)
        else:
            self.observation_space = spaces.Box(0, 255, (image_size, image_size, 3), dtype=np.uint8)
        self._frames: dict[State, np.ndarray] = {}
        self._model: GridModel | None = None
        self.state: State = self.start_state

    # -- dynamics ------------------------------------------------------------------------
    def cell(self, x: int, y: int) -> str:
        if 0 <= x < self.width and 0 <= y < self.height:
            return str(self.grid[y, x])
        return "#"

    def is_terminal(self, state: State) -> bool:
        """True for states where an episode ends: goal, cliff/dead, or every item taken."""
        char = self.cell(state[0], state[1])
        return char in "GX" or (bool(self.items) and all(state[2:]))

    def move(self, state: State, action: int) -> tuple[State, float]:
        """Deterministic effect of one (effective) action: the next state and its reward."""
        dx, dy = MOVES[action]
        x, y = state[0] + int(dx), state[1] + int(dy)
        if self.cell(x, y) == "#":
            x, y = state[0], state[1]
        flags = list(state[2:])
        reward = 0.0
        item = self.item_at.get((x, y))
        if item is not None and not flags[item]:
            flags[item] = 1
            reward = 1.0
        if self.cell(x, y) == "G":
            reward = 1.0
        return (x, y, *flags), reward

    def action_probs(self, state: State, action: int) -> np.ndarray:
        """``(A,)`` probabilities of the effective action given the chosen one."""
        probs = np.zeros(4)
        probs[action] = 1.0
        if self.cell(state[0], state[1]) == "~":
            probs = (1.0 - self.slip_prob) * probs + self.slip_prob / 4.0
        return probs

    # -- Gymnasium API -------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.state = self.start_state
        return self.observe(self.state), self._info(self.state, slipped=False)

    def step(self, action):
        if self.is_terminal(self.state):
            raise RuntimeError("step() called after the episode ended; call reset()")
        action = int(action)
        if not 0 <= action < 4:
            raise ValueError(f"action must be in [0, 4), got {action}")
        effective = action
        slipped = False
        if self.cell(self.state[0], self.state[1]) == "~" and (
            self.np_random.random() < self.slip_prob
        ):
            effective = int(self.np_random.integers(4))
            slipped = True
        self.state, reward = self.move(self.state, effective)
        terminated = self.is_terminal(self.state)
        return self.observe(self.state), reward, terminated, False, self._info(self.state, slipped)

    def _info(self, state: State, slipped: bool) -> dict:
        return {
            "position": (state[0], state[1]),
            "revisit_key": state,
            "items_collected": int(sum(state[2:])),
            "slipped": slipped,
        }

    def observe(self, state: State) -> np.ndarray:
        """The observation of any state (used to query a policy in every state)."""
        if self.obs_mode == "vector":
            return np.asarray(state, dtype=np.float32)
        return self.frame(state)

    def render(self):
        if self.render_mode == "rgb_array":
            return self.frame(self.state)
        return None

    # -- pixels --------------------------------------------------------------------------
    def frame(self, state: State) -> np.ndarray:
        """``(image_size, image_size, 3)`` uint8 top-down picture of a state: a fresh copy of
        a cached drawing, so a caller may keep or modify it."""
        frame = self._frames.get(state)
        if frame is None:
            frame = self._draw(state)
            self._frames[state] = frame
        return frame.copy()

    def _draw(self, state: State, cell: int = 16) -> np.ndarray:
        board = self.board(state[2:], cell)
        ax, ay = state[0] * cell + cell // 2, state[1] * cell + cell // 2
        cv2.circle(board, (ax, ay), cell // 2 - 1, (30, 80, 220), -1)
        side = max(self.height, self.width) * cell
        img = np.full((side, side, 3), 40, np.uint8)  # outside the map reads as wall
        oy, ox = (side - self.height * cell) // 2, (side - self.width * cell) // 2
        img[oy : oy + board.shape[0], ox : ox + board.shape[1]] = board
        return cv2.resize(img, (self.image_size, self.image_size), interpolation=cv2.INTER_AREA)

    def board(self, flags: tuple[int, ...] = (), cell: int = 16) -> np.ndarray:
        """``(H * cell, W * cell, 3)`` picture of the map without the agent; items whose
        flag is set (collected) are not drawn."""
        flags = tuple(flags) or (0,) * len(self.items)
        img = np.zeros((self.height * cell, self.width * cell, 3), np.uint8)
        for y, x in itertools.product(range(self.height), range(self.width)):
            char = self.cell(x, y)
            x0, y0 = x * cell, y * cell
            img[y0 : y0 + cell, x0 : x0 + cell] = CELL_COLORS[char]
            c = (x0 + cell // 2, y0 + cell // 2)
            r = cell // 2 - 2
            if char == "X":
                m = max(2, cell // 5)
                cv2.line(
                    img,
                    (x0 + m, y0 + m),
                    (x0 + cell - m - 1, y0 + cell - m - 1),
                    (255, 220, 220),
                    max(1, cell // 8),
                )
                cv2.line(
                    img,
                    (x0 + cell - m - 1, y0 + m),
                    (x0 + m, y0 + cell - m - 1),
                    (255, 220, 220),
                    max(1, cell // 8),
                )
            elif char == "G":
                star = [
                    (
                        c[0] + r * np.sin(k * np.pi / 5) * (1 if k % 2 == 0 else 0.45),
                        c[1] - r * np.cos(k * np.pi / 5) * (1 if k % 2 == 0 else 0.45),
                    )
                    for k in range(10)
                ]
                cv2.fillPoly(img, [np.array(star, np.int32)], (230, 180, 0))
            elif char == "S":
                tri = np.array([(c[0], c[1] - r), (c[0] - r, c[1] + r), (c[0] + r, c[1] + r)])
                cv2.polylines(img, [tri.astype(np.int32)], True, (120, 120, 120), 1)
            elif char == "I" and not flags[self.item_at[(x, y)]]:
                diamond = np.array(
                    [(c[0], c[1] - r), (c[0] + r, c[1]), (c[0], c[1] + r), (c[0] - r, c[1])]
                )
                cv2.fillPoly(img, [diamond.astype(np.int32)], (20, 170, 60))
        return img

    def policy_picture(
        self, policy: np.ndarray, highlight=(), flags: tuple[int, ...] = (), cell: int = 32
    ) -> np.ndarray:
        """The greedy action of every cell as an arrow, like the paper's Fig. 9(a).

        Args:
            policy: ``(S,)`` action per state of :meth:`model`.
            highlight: state indices to ring in orange (for example transient traps).
            flags: which item layer to draw (Gathering); default: no item collected.
            cell: pixels per cell.
        """
        model = self.model()
        flags = tuple(flags) or (0,) * len(self.items)
        img = self.board(flags, cell)
        highlight = set(highlight)
        for (x, y, *f), i in model.index.items():
            if tuple(f) != flags or model.terminal[i]:
                continue
            c = np.array([x * cell + cell // 2, y * cell + cell // 2])
            tip = c + MOVES[policy[i]] * (cell * 0.35)
            tail = c - MOVES[policy[i]] * (cell * 0.3)
            cv2.arrowedLine(
                img,
                tuple(int(v) for v in tail),
                tuple(int(v) for v in tip),
                (20, 20, 20),
                max(1, cell // 14),
                tipLength=0.4,
            )
            if i in highlight:
                cv2.circle(
                    img, tuple(int(v) for v in c), cell // 2 - 1, (255, 140, 0), max(2, cell // 10)
                )
        return img

    # -- exact model ---------------------------------------------------------------------
    def model(self) -> GridModel:
        """The exact model: every state, ``P(s'|s,a)``, rewards and terminal states."""
        if self._model is None:
            self._model = self._build_model()
        return self._model

    def solve(self) -> tuple[np.ndarray, np.ndarray]:
        """Optimal value and policy of this world by :func:`value_iteration`."""
        return value_iteration(self.model())

    def scripted_action(self) -> int:
        """The optimal action in the current state (privileged: uses the exact model)."""
        if getattr(self, "_scripted", None) is None:
            self._scripted = (self.model().index, self.solve()[1])
        index, policy = self._scripted
        return int(policy[index[self.state]])

    def _build_model(self) -> GridModel:
        cells = [
            (x, y)
            for y, x in itertools.product(range(self.height), range(self.width))
            if self.cell(x, y) != "#"
        ]
        flags = list(itertools.product((0, 1), repeat=len(self.items)))
        states = tuple((x, y, *f) for (x, y), f in itertools.product(cells, flags))
        index = {s: i for i, s in enumerate(states)}
        n = len(states)
        P = np.zeros((n, 4, n))
        R = np.zeros((n, 4, n))
        terminal = np.array([self.is_terminal(s) for s in states])
        for i, s in enumerate(states):
            if terminal[i]:
                continue
            outcomes = [self.move(s, e) for e in range(4)]
            for a in range(4):
                for e, p in enumerate(self.action_probs(s, a)):
                    if p > 0:
                        nxt, r = outcomes[e]
                        P[i, a, index[nxt]] += p
                        R[i, a, index[nxt]] = r
        return GridModel(states, index, P, R, terminal, index[self.start_state])


class CliffWalking(GridWorld):
    """Cliff-Walking of the paper (Fig. 7(a)): reach the star without falling off the cliff.

    ## Description
    A grid with a start (triangle), a goal (star), a cliff (red crosses) and a slip area
    (gray). The default map offers a short path along the cliff through the slip area and a
    longer safe path around it; the optimal policy takes the safe one (about 10 steps) and
    succeeds with probability above 0.99 within the horizon of 100 steps. Open floor beside
    the decisions that matter allows zero-reward cycles: the transient traps of the paper.

    ## Action space
    ``Discrete(4)``: 0 down, 1 up, 2 left, 3 right. Moving into a wall or off the map leaves
    the agent in place.

    ## Observation space
    ``obs="vector"``: ``Box(0, max, (2,), float32)``, the position ``(x, y)``.
    ``obs="pixels"``: ``Box(0, 255, (image_size, image_size, 3), uint8)``, a top-down RGB
    render (``image_size`` 64 by default).

    ## Reward
    1 on entering the goal, 0 otherwise (no step penalty).

    ## Episode end
    ``terminated`` on reaching the goal or entering a cliff cell (reward 0);
    ``truncated`` at the horizon (100 steps, the registered ``max_episode_steps``).

    ## Randomness
    In a slip cell the chosen action is replaced by a uniformly random one with
    probability ``slip_prob`` (0.4).

    ## Info
    ``position`` ``(x, y)``; ``revisit_key`` the hashable state ``(x, y)``;
    ``items_collected`` (always 0); ``slipped`` whether this step's action was replaced.

    ## Arguments
    ``layout`` map text or file path (see :mod:`worlds.grid` for the legend; default
    ``worlds/layouts/cliff.txt``), ``obs`` ``"vector"`` or ``"pixels"``, ``image_size``,
    ``slip_prob``, ``render_mode`` (``"rgb_array"``).
    """

    default_layout_name = "cliff"


class Gathering(GridWorld):
    """Gathering of the paper (Fig. 7(b)): collect the three green diamonds.

    ## Description
    A grid with a start, three items (green diamonds), dead cells (red crosses) and slip
    areas (gray). Collected items disappear from the picture. Maximum return 3.

    ## Action space
    ``Discrete(4)``: 0 down, 1 up, 2 left, 3 right.

    ## Observation space
    ``obs="vector"``: ``Box(0, max, (2 + n_items,), float32)``: ``(x, y)`` and one 0/1 flag
    per item (collected). The paper gives ``(x, y, sum r)``; the count alone is not Markov
    when items can be taken in any order, the flags are (and the picture shows them too).
    ``obs="pixels"``: top-down RGB render, as in :class:`CliffWalking`.

    ## Reward
    +1 the first time each item is entered, 0 otherwise.

    ## Episode end
    ``terminated`` when every item is collected or on entering a dead cell; ``truncated``
    at the horizon (150 steps).

    ## Randomness
    Slip cells as in :class:`CliffWalking` (p = 0.4).

    ## Info
    ``position``; ``revisit_key`` the state ``(x, y, f_1, f_2, f_3)``; ``items_collected``;
    ``slipped``.

    ## Arguments
    As :class:`CliffWalking`; default map ``worlds/layouts/gathering.txt``.
    """

    default_layout_name = "gathering"


# -- planning on the exact model ---------------------------------------------------------
def value_iteration(
    model: GridModel, tol: float = 1e-10, tie_discount: float = 0.95, max_iter: int = 100_000
) -> tuple[np.ndarray, np.ndarray]:
    """Optimal undiscounted value and a proper optimal policy of a grid model.

    The objective is the expected total reward with gamma = 1: for Cliff-Walking (reward 1
    at the goal only) this is MAXPROB, the probability of reaching the goal; for Gathering
    the expected number of items. Undiscounted optimal actions tie wherever time is free
    (a step that loops costs nothing), so among the optimal actions the policy prefers the
    one that earns reward soonest (a discounted value iteration, ``tie_discount``, restricted
    to the optimal actions); that choice never lowers the undiscounted value.

    Returns:
        value: ``(S,)`` optimal expected total reward from each state (0 at terminals).
        policy: ``(S,)`` int action per state.
    """
    expected_r = model.expected_reward  # (S, A)
    value = np.zeros(model.num_states)
    for _ in range(max_iter):
        q = expected_r + model.P @ value  # (S, A)
        new = q.max(axis=1)
        if np.abs(new - value).max() < tol:
            value = new
            break
        value = new
    q = expected_r + model.P @ value
    allowed = q >= q.max(axis=1, keepdims=True) - 1e-7  # (S, A) optimal actions
    tie = np.zeros(model.num_states)
    for _ in range(max_iter):
        qt = np.where(allowed, expected_r + tie_discount * (model.P @ tie), -np.inf)
        new = qt.max(axis=1)
        if np.abs(new - tie).max() < tol:
            tie = new
            break
        tie = new
    policy = np.where(allowed, expected_r + tie_discount * (model.P @ tie), -np.inf).argmax(1)
    return value, policy


def epsilon_soft_q(model: GridModel, epsilon: float, horizon: int) -> np.ndarray:
    """``(S, A)`` action values of the best epsilon-soft policy within ``horizon`` steps.

    The fixed point that on-policy Monte Carlo control with epsilon-greedy exploration
    (the paper's grid agents) converges to: ``Q = R + P V``, ``V = (1 - epsilon) max_a Q +
    epsilon mean_a Q``, from ``V = 0`` with ``horizon`` steps to go (undiscounted).
    """
    reward = model.expected_reward  # (S, A)
    value = np.zeros(model.num_states)
    for _ in range(horizon - 1):
        q = reward + model.P @ value  # (S, A)
        value = (1 - epsilon) * q.max(1) + epsilon * q.mean(1)
    return reward + model.P @ value


def policy_return(model: GridModel, policy: np.ndarray, horizon: int) -> float:
    """Exact expected return from the start within ``horizon`` steps.

    Args:
        model: the exact model.
        policy: ``(S,)`` action per state (stationary) or ``(H, S)`` per time step.
        horizon: number of steps.
    """
    policy = np.asarray(policy)
    rows = np.arange(model.num_states)
    reward = model.expected_reward  # (S, A)
    dist = np.zeros(model.num_states)  # (S,) probability of being in s and still running
    dist[model.start] = 1.0
    total = 0.0
    for t in range(horizon):
        pol = policy[t] if policy.ndim == 2 else policy
        total += float(dist @ reward[rows, pol])
        dist = dist @ model.P[rows, pol]
    return total
