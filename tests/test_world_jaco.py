"""Tests for Jaco grasping: Gymnasium conformance, random moves, wall, grasp, revisit keys.

Map cells are ``(row, col)``: row 0 is the far row (x = 0.6 m), row 3 the start row
(x = 0.3 m); column 0 is y = 0.3 m, column 6 y = -0.3 m. The start is (3, 0), the cube
(3, 6), the wall (3, 2..4), the straight line row 2. Actions: 0 forward, 1 back, 2 left,
3 right.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("dm_control")

import gymnasium as gym  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402
from gymnasium.wrappers import TimeLimit  # noqa: E402
from helpers import rollout

from worlds.jaco import BACK, FORWARD, LEFT, MOVES, RIGHT, JacoGrasp, cell_xy, revisit_key  # noqa: E402

HORIZON = 100
INFO_KEYS = {"position", "revisit_key", "slipped", "collided", "grasped"}


@pytest.fixture(scope="module")
def vec_env():
    """One unwrapped vector env shared by the tests that only move the hand around."""
    env = JacoGrasp(obs="vector")
    yield env
    env.close()


@pytest.fixture(scope="module")
def det_env():
    """Random moves off: every move is the chosen one."""
    env = JacoGrasp(obs="vector", slip_prob=0.0)
    yield env
    env.close()


@pytest.fixture(scope="module")
def pix_env():
    env = JacoGrasp()
    yield env
    env.close()


def free_cells(env):
    return [(r, c) for r in range(env.rows) for c in range(env.cols) if env.char((r, c)) in ".~SC"]


# ------------------------------------------------------------------ Gymnasium conformance


@pytest.mark.parametrize("obs", ["pixels", "vector"])
def test_check_env(obs):
    spec = gym.envs.registration.EnvSpec(
        "JacoGraspTest-v0", entry_point="worlds.jaco:JacoGrasp", max_episode_steps=HORIZON
    )
    env = gym.make(spec, obs=obs)
    assert env.spec.max_episode_steps == HORIZON
    check_env(env.unwrapped, skip_render_check=False)
    env.close()


def test_same_seed_same_trajectory(pix_env):
    """Same seed and actions: identical pictures, rewards, flags and infos."""
    actions = np.random.default_rng(5).choice([FORWARD, FORWARD, RIGHT, BACK, LEFT], size=150)
    env_b = TimeLimit(JacoGrasp(), HORIZON)
    trace_a = rollout(TimeLimit(pix_env, HORIZON), actions, seed=3)
    trace_b = rollout(env_b, actions, seed=3)
    assert len(trace_a) == len(trace_b)
    for step_a, step_b in zip(trace_a, trace_b, strict=True):
        np.testing.assert_array_equal(step_a[0], step_b[0])
        assert step_a[1:] == step_b[1:]
    assert any(step[-1]["slipped"] for step in trace_a), "the seed was never exercised"
    env_b.close()


def test_different_seeds_differ(vec_env):
    actions = [FORWARD] + [RIGHT] * 6 + [BACK]  # the risky path, repeated
    keys = []
    for seed in (0, 1):
        trace = rollout(TimeLimit(vec_env, HORIZON), actions * 10, seed=seed)
        keys.append([step[-1]["revisit_key"] for step in trace])
    assert keys[0] != keys[1]


@pytest.mark.parametrize("size", [64, 32])
def test_pixel_observation_shape_and_dtype(size):
    env = JacoGrasp() if size == 64 else JacoGrasp(image_size=size)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.shape == (size, size, 3)
    assert obs.shape == (size, size, 3) and obs.dtype == np.uint8
    assert env.observation_space.contains(obs)
    assert env.render().shape == (size, size, 3)
    assert env.scene.model.vis.global_.offwidth == size  # offscreen buffer sized to the image
    assert env.scene.model.vis.quality.shadowsize == 0
    obs, *_ = env.step(FORWARD)
    assert obs.shape == (size, size, 3) and obs.dtype == np.uint8
    env.close()


def test_vector_observation_shape_dtype_values(vec_env):
    obs, info = vec_env.reset(seed=0)
    assert vec_env.observation_space.shape == (6,)
    assert obs.shape == (6,) and obs.dtype == np.float32
    np.testing.assert_allclose(obs, [0.3, 0.3, 0.07, 0.0, -0.6, -0.04], atol=1e-4)
    np.testing.assert_allclose(obs[:3], info["position"], atol=1e-6)
    for action in [FORWARD, FORWARD, RIGHT, RIGHT, RIGHT, RIGHT, RIGHT, RIGHT, BACK, BACK]:
        obs, *_ = vec_env.step(action)
        assert obs.dtype == np.float32 and vec_env.observation_space.contains(obs)
        assert np.all(np.isfinite(obs))


def test_observations_are_finite_and_fresh(pix_env):
    first, _ = pix_env.reset(seed=0)
    pristine = first.copy()
    first[...] = 0
    again, _ = pix_env.reset(seed=0)
    np.testing.assert_array_equal(again, pristine)
    moved, *_ = pix_env.step(FORWARD)
    assert not np.array_equal(moved, pristine)


def test_info_keys_and_types(vec_env):
    _, info = vec_env.reset(seed=0)
    assert set(info) == INFO_KEYS
    assert len(info["position"]) == 3 and all(isinstance(v, float) for v in info["position"])
    hash(info["revisit_key"])
    _, _, _, _, info = vec_env.step(FORWARD)
    assert set(info) == INFO_KEYS


@pytest.mark.parametrize(
    "kwargs", [{"obs": "rgb"}, {"image_size": 4}, {"slip_prob": 1.5}, {"render_mode": "human"}]
)
def test_bad_constructor_arguments(kwargs):
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        JacoGrasp(**kwargs)


def test_bad_action_and_step_after_end(det_env):
    det_env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        det_env.step(4)
    det_env.state = ("at", 2, 3)
    det_env.step(BACK)  # into the wall
    with pytest.raises(RuntimeError, match="reset"):
        det_env.step(FORWARD)


def test_render_mode_none_and_close():
    env = JacoGrasp(render_mode=None)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (64, 64, 3) and env.render() is None
    assert env.scene._renderer is not None
    env.close()
    assert env.scene._renderer is None
    env.close()  # twice is fine
    vector = JacoGrasp(obs="vector")
    vector.reset(seed=0)
    vector.step(FORWARD)
    assert vector.scene._renderer is None  # vector observations never open a renderer
    vector.close()


# ------------------------------------------------------------------ episode ends


def test_truncated_exactly_at_horizon():
    """Pushing forward at the far edge is safe and never grasps: truncation at step 100."""
    env = TimeLimit(JacoGrasp(obs="vector", slip_prob=0.0), HORIZON)
    env.reset(seed=0)
    for t in range(1, HORIZON + 1):
        _, reward, terminated, truncated, info = env.step(FORWARD)
        assert reward == 0.0 and not terminated
        assert truncated == (t == HORIZON), t
    assert not info["grasped"] and not info["collided"]
    env.close()


def test_grasp_terminates_with_reward_one():
    env = TimeLimit(JacoGrasp(obs="vector", slip_prob=0.0), HORIZON)
    env.reset(seed=0)
    rewards = []
    for _ in range(HORIZON):
        obs, reward, terminated, truncated, info = env.step(env.unwrapped.scripted_action())
        rewards.append(reward)
        if terminated:
            break
    assert len(rewards) == 10 and rewards[-1] == 1.0 and sum(rewards) == 1.0  # the safe path
    assert terminated and not truncated and info["grasped"] and not info["collided"]
    x, y, z = info["position"]
    assert (round(x, 3), round(y, 3)) == (0.3, -0.3) and z == pytest.approx(0.19, abs=1e-4)
    np.testing.assert_allclose(obs[3:], [0.0, 0.0, -0.04], atol=1e-4)  # cube in the hand, lifted
    env.close()


def test_grasp_picture_shows_the_lift(pix_env):
    resting, _ = pix_env.reset(seed=0)
    lifted = pix_env.frame(("grasp", 3, 6))
    elsewhere = pix_env.frame(("at", 0, 0))

    def red_rows(img):
        r, g, b = (img[..., i].astype(int) for i in range(3))
        rows = np.nonzero(((r > 150) & (g < 60) & (b < 60)).any(axis=1))[0]
        return rows.min(), rows.max()

    assert red_rows(lifted)[0] < red_rows(resting)[0]  # the cube is higher in the picture
    assert red_rows(elsewhere) == red_rows(resting)  # it rests until it is grasped


# ------------------------------------------------------------------ random moves


def test_random_move_frequency_in_straight_line(vec_env):
    """From (2, 1) every move lands on a distinct free cell: 0.7 intended, 0.1 each other."""
    n, p = 4000, 0.4
    vec_env.reset(seed=0)
    counts: dict[tuple, int] = {}
    slipped = 0
    for _ in range(n):
        vec_env.state = ("at", 2, 1)
        _, _, terminated, _, info = vec_env.step(FORWARD)
        assert not terminated
        counts[vec_env.cell] = counts.get(vec_env.cell, 0) + 1
        slipped += info["slipped"]
    expected = {(1, 1): 0.7, (3, 1): 0.1, (2, 0): 0.1, (2, 2): 0.1}
    assert set(counts) == set(expected)
    for cell, q in expected.items():
        assert abs(counts[cell] / n - q) < 4 * math.sqrt(q * (1 - q) / n), (cell, counts[cell])
    assert abs(slipped / n - p) < 4 * math.sqrt(p * (1 - p) / n)


def test_no_random_moves_off_the_straight_line(vec_env):
    vec_env.reset(seed=0)
    for cell, action, target in [((1, 1), LEFT, (1, 0)), ((3, 0), RIGHT, (3, 1))] * 100:
        vec_env.state = ("at", *cell)
        _, _, _, _, info = vec_env.step(action)
        assert vec_env.cell == target and not info["slipped"]
    assert all(vec_env.in_straight_line((2, c)) for c in range(7))
    assert not any(vec_env.in_straight_line((r, c)) for r in (0, 1, 3) for c in range(7))


def test_random_moves_make_the_short_path_risky(vec_env):
    """Cliff analogy: along the straight line (forward, right x 6, back) about 0.63 of the
    episodes succeed (exact value from the grid model: 0.634); the safe path 0.9966."""

    def success(policy, episodes, seed):
        wins = 0
        vec_env.reset(seed=seed)
        for _ in range(episodes):
            vec_env.reset()
            for _ in range(HORIZON):
                _, reward, terminated, _, _ = vec_env.step(policy())
                if terminated:
                    wins += reward == 1.0
                    break
        return wins / episodes

    def straight_line():
        row, col = vec_env.cell
        if col == 6 or row < 2:
            return BACK
        return FORWARD if row == 3 else RIGHT

    p_risky = success(straight_line, 400, seed=11)
    p_safe = success(vec_env.scripted_action, 400, seed=12)
    assert 0.5 < p_risky < 0.8, p_risky
    assert p_safe >= 0.97, p_safe


# ------------------------------------------------------------------ wall


@pytest.mark.parametrize(
    "cell, action",
    [((2, 2), BACK), ((2, 3), BACK), ((2, 4), BACK), ((3, 1), RIGHT), ((3, 5), LEFT)],
)
def test_move_into_wall_ends_episode_with_zero(det_env, cell, action):
    det_env.reset(seed=0)
    det_env.state = ("at", *cell)
    _, reward, terminated, truncated, info = det_env.step(action)
    assert reward == 0.0 and terminated and not truncated
    assert info["collided"] and not info["grasped"]
    # The hand stops halfway into the wall cell, at the wall's face.
    x0, y0 = cell_xy(*cell)
    dx, dy = np.subtract(cell_xy(3, 3), cell_xy(2, 3)), np.subtract(cell_xy(3, 1), cell_xy(3, 0))
    step = {BACK: dx, RIGHT: dy, LEFT: -dy}[action]
    np.testing.assert_allclose(info["position"][:2], np.add((x0, y0), step / 2), atol=1e-4)


def test_wall_contacts_match_the_map(vec_env):
    """MuJoCo agrees: no contact with the wall over any free cell, contact at each hit."""
    scene = vec_env.scene
    for cell in free_cells(vec_env):
        assert scene.wall_contacts(vec_env.pose(("at", *cell))) == 0, cell
    hits = [(2, 2, BACK), (2, 3, BACK), (2, 4, BACK), (3, 1, RIGHT), (3, 5, LEFT)]
    for hit in hits:
        assert scene.wall_contacts(vec_env.pose(("hit", *hit))) > 0, hit


def test_moves_off_the_grid_are_blocked(vec_env):
    vec_env.reset(seed=0)
    for cell, action in [((3, 0), LEFT), ((3, 0), BACK), ((0, 3), FORWARD), ((1, 6), RIGHT)]:
        vec_env.state = ("at", *cell)
        _, reward, terminated, _, info = vec_env.step(action)
        assert vec_env.cell == cell and reward == 0.0 and not terminated and not info["collided"]


# ------------------------------------------------------------------ scripted policy, keys


def test_scripted_policy_solves_nine_of_ten_seeds():
    env = TimeLimit(JacoGrasp(obs="vector"), HORIZON)
    returns = []
    for seed in range(10):
        env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            _, reward, terminated, truncated, _ = env.step(env.unwrapped.scripted_action())
            total += reward
            done = terminated or truncated
        returns.append(total)
    assert sum(r == JacoGrasp.max_return for r in returns) >= 9, returns
    env.close()


def test_revisit_key_precision(vec_env):
    assert revisit_key(0.34, -0.26) == (3, -3) and revisit_key(0.36, 0.04) == (4, 0)
    keys = set()
    for cell in free_cells(vec_env):
        pose = vec_env.pose(("at", *cell))
        x, y = cell_xy(*cell)
        np.testing.assert_allclose(pose.grip, [x, y, 0.07], atol=1e-4)  # inverse kinematics
        vec_env.state = ("at", *cell)
        info = vec_env._info(slipped=False)
        assert info["revisit_key"] == (round(x / 0.1), round(y / 0.1))
        keys.add(info["revisit_key"])
    assert len(keys) == len(free_cells(vec_env))  # one key per cell: 0.1 m apart
    vec_env.reset(seed=0)


def test_every_state_has_its_own_revisit_key(vec_env):
    # Collision poses sit halfway into a wall cell, on the 0.1 m rounding boundary, and the
    # grasp pose above the cube's cell: each end state keeps a key of its own.
    states = [("at", *cell) for cell in free_cells(vec_env)]
    for cell in free_cells(vec_env):
        for action in range(4):
            d_row, d_col = MOVES[action]
            target = (cell[0] + d_row, cell[1] + d_col)
            if vec_env.char(target) == "#":
                states.append(("hit", *cell, action))
            elif vec_env.char(target) == "C":
                states.append(("grasp", *target))
    states = list(dict.fromkeys(states))
    assert sum(s[0] == "hit" for s in states) >= 3 and any(s[0] == "grasp" for s in states)
    keys = []
    for state in states:
        vec_env.state = state
        keys.append(vec_env._info(slipped=False)["revisit_key"])
    assert len(set(keys)) == len(states)
    vec_env.reset(seed=0)
