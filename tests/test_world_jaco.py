"""Tests for Jaco grasping: Gymnasium conformance, random moves, wall, grasp, revisit keys.

Map cells are ``(row, col)``: row 0 is the far row (x = 0.6 m), row 3 the start row
(x = 0.3 m); column 0 is y = 0.3 m, column 6 y = -0.3 m. The start is (3, 0), the cube
(3, 6), the wall (3, 2..4), the straight line row 2. Actions: 0 forward, 1 back, 2 left,
3 right. The general tests run over both controls; the lattice's own tests use
``control="lattice"``, the physics tests ``control="continuous"`` (the default).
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

from worlds.jaco import (  # noqa: E402
    BACK,
    CONTROLS,
    FORWARD,
    LEFT,
    MOVES,
    RIGHT,
    JacoGrasp,
    cell_xy,
    in_straight_band,
    revisit_key,
)

HORIZON = 100
INFO_KEYS = {"position", "revisit_key", "slipped", "collided", "grasped"}
LATTICE = {"control": "lattice"}
# Chosen moves into the wall from the start (3, 0), slips off: (path, the cell it ends on)
INTO_WALL = [
    ([RIGHT, RIGHT], (3, 1)),
    ([FORWARD, RIGHT, RIGHT, BACK], (2, 2)),
    ([FORWARD, RIGHT, RIGHT, RIGHT, BACK], (2, 3)),
    ([FORWARD, RIGHT, RIGHT, RIGHT, RIGHT, BACK], (2, 4)),
    ([FORWARD] + [RIGHT] * 5 + [BACK, LEFT], (3, 5)),
]


@pytest.fixture(scope="module")
def vec_env():
    """One unwrapped lattice vector env shared by the tests that only move the hand around."""
    env = JacoGrasp(obs="vector", **LATTICE)
    yield env
    env.close()


@pytest.fixture(scope="module")
def det_env():
    """Lattice, random moves off: every move is the chosen one."""
    env = JacoGrasp(obs="vector", slip_prob=0.0, **LATTICE)
    yield env
    env.close()


@pytest.fixture(scope="module")
def pix_env():
    env = JacoGrasp(**LATTICE)
    yield env
    env.close()


@pytest.fixture(scope="module")
def phys_env():
    """One unwrapped continuous (physics) vector env."""
    env = JacoGrasp(obs="vector")
    yield env
    env.close()


@pytest.fixture(scope="module")
def phys_det_env():
    """Continuous, random moves off (the target's error stays)."""
    env = JacoGrasp(obs="vector", slip_prob=0.0)
    yield env
    env.close()


def free_cells(env):
    return [(r, c) for r in range(env.rows) for c in range(env.cols) if env.char((r, c)) in ".~SC"]


def play(env, actions, seed=0):
    """Reset, then take ``actions`` until the episode ends; return the last step's data."""
    _, info = env.reset(seed=seed)
    out = (None, 0.0, False, False, info)
    for action in actions:
        out = env.step(action)
        if out[2] or out[3]:
            break
    return out


# ------------------------------------------------------------------ Gymnasium conformance


@pytest.mark.parametrize("control", CONTROLS)
@pytest.mark.parametrize("obs", ["pixels", "vector"])
def test_check_env(obs, control):
    spec = gym.envs.registration.EnvSpec(
        "JacoGraspTest-v0", entry_point="worlds.jaco:JacoGrasp", max_episode_steps=HORIZON
    )
    env = gym.make(spec, obs=obs, control=control)
    assert env.spec.max_episode_steps == HORIZON
    check_env(env.unwrapped, skip_render_check=False)
    env.close()


def test_continuous_is_the_default():
    env = JacoGrasp(obs="vector")
    assert env.control == "continuous" and env.continuous
    assert env.scene.model.nu == 9 and env.scene.model.ngravcomp > 0  # servos, gravity comp
    env.close()


@pytest.mark.parametrize("control", CONTROLS)
def test_same_seed_same_trajectory(control):
    """Same seed and actions: identical pictures, rewards, flags and infos."""
    actions = np.random.default_rng(5).choice([FORWARD, FORWARD, RIGHT, BACK, LEFT], size=150)
    env_a = TimeLimit(JacoGrasp(control=control), HORIZON)
    env_b = TimeLimit(JacoGrasp(control=control), HORIZON)
    trace_a = rollout(env_a, actions, seed=3)
    trace_b = rollout(env_b, actions, seed=3)
    assert len(trace_a) == len(trace_b)
    for step_a, step_b in zip(trace_a, trace_b, strict=True):
        np.testing.assert_array_equal(step_a[0], step_b[0])
        assert step_a[1:] == step_b[1:]
    assert any(step[-1]["slipped"] for step in trace_a), "the seed was never exercised"
    env_a.close()
    env_b.close()


@pytest.mark.parametrize("control", CONTROLS)
def test_different_seeds_differ(control):
    env = TimeLimit(JacoGrasp(obs="vector", control=control), HORIZON)
    actions = [FORWARD] + [RIGHT] * 6 + [BACK]  # the risky path, repeated
    keys = []
    for seed in (0, 1):
        trace = rollout(env, actions * 10, seed=seed)
        keys.append([step[-1]["revisit_key"] for step in trace])
    assert keys[0] != keys[1]
    env.close()


@pytest.mark.parametrize("control", CONTROLS)
@pytest.mark.parametrize("size", [64, 32])
def test_pixel_observation_shape_and_dtype(size, control):
    env = JacoGrasp(control=control) if size == 64 else JacoGrasp(image_size=size, control=control)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.shape == (size, size, 3)
    assert obs.shape == (size, size, 3) and obs.dtype == np.uint8
    assert env.observation_space.contains(obs)
    assert env.render().shape == (size, size, 3)
    assert env.scene.model.vis.global_.offwidth == size  # offscreen buffer sized to the image
    assert env.scene.model.vis.quality.shadowsize == 0
    obs, *_ = env.step(FORWARD)
    assert obs.shape == (size, size, 3) and obs.dtype == np.uint8
    np.testing.assert_array_equal(env.render(), obs)  # the picture of the current state
    env.close()


@pytest.mark.parametrize("control", CONTROLS)
def test_vector_observation_shape_dtype_values(control):
    env = JacoGrasp(obs="vector", control=control)
    obs, info = env.reset(seed=0)
    assert env.observation_space.shape == (6,)
    assert obs.shape == (6,) and obs.dtype == np.float32
    np.testing.assert_allclose(obs, [0.3, 0.3, 0.07, 0.0, -0.6, -0.04], atol=1e-4)
    np.testing.assert_allclose(obs[:3], info["position"], atol=1e-6)
    for action in [FORWARD, FORWARD, RIGHT, RIGHT, RIGHT, RIGHT, RIGHT, RIGHT, BACK, BACK]:
        obs, _, terminated, _, info = env.step(action)
        assert obs.dtype == np.float32 and env.observation_space.contains(obs)
        assert np.all(np.isfinite(obs))
        np.testing.assert_allclose(obs[:3], info["position"], atol=1e-6)
        if terminated:
            break
    env.close()


@pytest.mark.parametrize("control", CONTROLS)
def test_observations_are_finite_and_fresh(control):
    env = JacoGrasp(control=control)
    first, _ = env.reset(seed=0)
    pristine = first.copy()
    first[...] = 0
    again, _ = env.reset(seed=0)
    np.testing.assert_array_equal(again, pristine)
    moved, *_ = env.step(FORWARD)
    assert not np.array_equal(moved, pristine)
    env.close()


@pytest.mark.parametrize("control", CONTROLS)
def test_info_keys_and_types(control):
    env = JacoGrasp(obs="vector", control=control)
    _, info = env.reset(seed=0)
    assert set(info) == INFO_KEYS
    assert len(info["position"]) == 3 and all(isinstance(v, float) for v in info["position"])
    hash(info["revisit_key"])
    _, _, _, _, info = env.step(FORWARD)
    assert set(info) == INFO_KEYS
    env.close()


@pytest.mark.parametrize(
    "kwargs",
    [
        {"obs": "rgb"},
        {"image_size": 4},
        {"slip_prob": 1.5},
        {"render_mode": "human"},
        {"control": "physics"},
    ],
)
def test_bad_constructor_arguments(kwargs):
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        JacoGrasp(**kwargs)


@pytest.mark.parametrize("control", CONTROLS)
def test_bad_action_and_step_after_end(control):
    env = JacoGrasp(obs="vector", slip_prob=0.0, control=control)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(4)
    _, _, terminated, _, _ = play(env, [RIGHT, RIGHT])  # into the wall
    assert terminated
    with pytest.raises(RuntimeError, match="reset"):
        env.step(FORWARD)
    env.close()


@pytest.mark.parametrize("options", [{"cell": (3, 3)}, {"cell": (3, 6)}, {"cel": (2, 2)}])
def test_bad_reset_options(phys_env, options):
    with pytest.raises(ValueError, match="option"):
        phys_env.reset(seed=0, options=options)


@pytest.mark.parametrize("control", CONTROLS)
def test_reset_options_start_elsewhere(control):
    env = JacoGrasp(obs="vector", control=control)
    _, info = env.reset(seed=0, options={"cell": (1, 4)})
    np.testing.assert_allclose(info["position"][:2], cell_xy(1, 4), atol=1e-6)
    assert env.cell == (1, 4)
    if control == "continuous":
        assert info["revisit_key"] == (0, 0)  # keys are relative to the episode's start
    _, info = env.reset(seed=0)
    np.testing.assert_allclose(info["position"][:2], cell_xy(3, 0), atol=1e-6)
    env.close()


@pytest.mark.parametrize("control", CONTROLS)
def test_render_mode_none_and_close(control):
    env = JacoGrasp(render_mode=None, control=control)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (64, 64, 3) and env.render() is None
    assert env.scene._renderer is not None
    env.close()
    assert env.scene._renderer is None
    env.close()  # twice is fine
    vector = JacoGrasp(obs="vector", control=control)
    vector.reset(seed=0)
    vector.step(FORWARD)
    assert vector.scene._renderer is None  # vector observations never open a renderer
    vector.close()


# ------------------------------------------------------------------ episode ends


@pytest.mark.parametrize("control", CONTROLS)
def test_truncated_exactly_at_horizon(control):
    """Pushing forward at the far edge is safe and never grasps: truncation at step 100."""
    env = TimeLimit(JacoGrasp(obs="vector", slip_prob=0.0, control=control), HORIZON)
    env.reset(seed=0)
    for t in range(1, HORIZON + 1):
        _, reward, terminated, truncated, info = env.step(FORWARD)
        assert reward == 0.0 and not terminated
        assert truncated == (t == HORIZON), t
    assert not info["grasped"] and not info["collided"]
    assert info["position"][0] == pytest.approx(0.6, abs=0.015)  # held at the far edge
    env.close()


@pytest.mark.parametrize("control", CONTROLS)
def test_grasp_terminates_with_reward_one(control):
    env = TimeLimit(JacoGrasp(obs="vector", slip_prob=0.0, control=control), HORIZON)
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
    tol = 1e-3 if control == "lattice" else 0.02
    assert (x, y) == (pytest.approx(0.3, abs=tol), pytest.approx(-0.3, abs=tol))
    assert z == pytest.approx(0.19, abs=1e-4)
    np.testing.assert_allclose(obs[3:], [0.0, 0.0, -0.04], atol=1e-4)  # cube in the hand, lifted
    env.close()


def red_rows(img):
    r, g, b = (img[..., i].astype(int) for i in range(3))
    rows = np.nonzero(((r > 150) & (g < 60) & (b < 60)).any(axis=1))[0]
    return rows.min(), rows.max()


def test_grasp_picture_shows_the_lift(pix_env):
    resting, _ = pix_env.reset(seed=0)
    lifted = pix_env.frame(("grasp", 3, 6))
    elsewhere = pix_env.frame(("at", 0, 0))
    assert red_rows(lifted)[0] < red_rows(resting)[0]  # the cube is higher in the picture
    assert red_rows(elsewhere) == red_rows(resting)  # it rests until it is grasped


def test_continuous_grasp_picture_shows_the_lift():
    env = JacoGrasp(slip_prob=0.0)
    resting, _ = env.reset(seed=0)
    frames = [env.step(env.scripted_action())[0] for _ in range(10)]
    assert env.done and env.state[0] == "grasp"
    assert red_rows(frames[-1])[0] < red_rows(resting)[0]  # lifted in the last picture
    assert red_rows(frames[0]) == red_rows(resting)  # it rests until it is grasped
    with pytest.raises(ValueError, match="current"):
        env.frame(("at", 0, 0))  # physics has no pictures of other states
    env.close()


# ------------------------------------------------------------------ random moves (lattice)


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


def success_rate(env, policy, episodes, seed):
    wins = 0
    env.reset(seed=seed)
    for _ in range(episodes):
        env.reset()
        for _ in range(HORIZON):
            _, reward, terminated, _, _ = env.step(policy())
            if terminated:
                wins += reward == 1.0
                break
    return wins / episodes


def straight_line_policy(env):
    """The short route: forward onto the straight line, right along it, back onto the cube."""

    def policy():
        row, col = env.cell
        if col == 6 or row < 2:
            return BACK
        return FORWARD if row == 3 else RIGHT

    return policy


def test_random_moves_make_the_short_path_risky(vec_env):
    """Cliff analogy: along the straight line (forward, right x 6, back) about 0.63 of the
    episodes succeed (exact value from the grid model: 0.634); the safe path 0.9966."""
    p_risky = success_rate(vec_env, straight_line_policy(vec_env), 400, seed=11)
    p_safe = success_rate(vec_env, vec_env.scripted_action, 400, seed=12)
    assert 0.5 < p_risky < 0.8, p_risky
    assert p_safe >= 0.97, p_safe


# ------------------------------------------------------------------ wall (lattice)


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


# ------------------------------------------------------------------ physics (continuous)


def test_positions_are_continuous_and_vary_across_seeds(phys_det_env):
    """The hand lands near, not on, the 0.1 m lattice, and elsewhere for another seed."""
    actions = [FORWARD, FORWARD, RIGHT, RIGHT, RIGHT, LEFT, BACK]
    paths = []
    for seed in range(4):
        phys_det_env.reset(seed=seed)
        path = []
        for action in actions:
            _, _, terminated, _, info = phys_det_env.step(action)
            assert not terminated
            path.append(info["position"][:2])
        paths.append(np.array(path))
    for path in paths:
        off = np.abs(path / 0.1 - np.round(path / 0.1))  # distance to the lattice, in cells
        assert np.all(off.max(axis=1) > 1e-3)  # never exactly on a lattice point (0.1 mm)
        assert np.all(off.max(axis=1) < 0.2)  # but within 2 cm of the targeted one
    for a in range(4):
        for b in range(a + 1, 4):
            assert np.all(np.abs(paths[a] - paths[b]).max(axis=1) > 1e-5)


def test_moves_track_the_target_within_centimetres(phys_det_env):
    """Every move between two free lattice points, from rest: the hand ends within 2 cm of
    the target's point (3 mm target error plus servo lag), never touching the wall."""
    env = phys_det_env
    for cell in free_cells(env):
        if env.char(cell) == "C":
            continue
        for action in range(4):
            target = (cell[0] + MOVES[action][0], cell[1] + MOVES[action][1])
            if env.char(target) == "#":
                continue
            env.reset(seed=action, options={"cell": cell})
            _, reward, terminated, _, info = env.step(action)
            if env.char(target) == "|":
                target = cell
            assert not info["collided"], (cell, action)
            assert terminated == (env.char(target) == "C") == (reward == 1.0), (cell, action)
            if not terminated:
                np.testing.assert_allclose(info["position"][:2], cell_xy(*target), atol=0.02)
                assert info["position"][2] == pytest.approx(0.07, abs=0.005)


@pytest.mark.parametrize("path, cell", INTO_WALL)
def test_chosen_move_into_wall_ends_with_zero_by_contact(phys_det_env, path, cell):
    env = phys_det_env
    _, info = env.reset(seed=0)
    for action in path[:-1]:
        _, _, terminated, _, info = env.step(action)
        assert not terminated and not info["collided"]
    assert env.cell == cell
    before = info
    _, reward, terminated, truncated, info = env.step(path[-1])
    assert reward == 0.0 and terminated and not truncated
    assert info["collided"] and not info["grasped"]
    assert env.scene.wall_contacts(env.scene.current()) > 0  # MuJoCo: the hand is on the wall
    assert info["revisit_key"] == ("hit", *before["revisit_key"], path[-1])
    # Stopped at the wall's face (x = 0.34 m or |y| = 0.1 m), short of the target point.
    x, y, _ = info["position"]
    if path[-1] == BACK:
        assert 0.34 < x < 0.4
    else:
        assert 0.1 < abs(y) < 0.2


def test_slips_only_in_the_straight_line_band_at_slip_prob(phys_env):
    """Hold the hand on the straight line by pushing left at its end (and come back when
    thrown off): the steps that start within 0.05 m of x = 0.4 m slip at about 0.4, the
    others never."""
    env, n_band, slips_band, n_off = phys_env, 0, 0, 0
    env.reset(seed=7)
    x = env.scene.current().grip[0]
    for _ in range(500):
        row = env.cell[0]
        action = LEFT if row == 2 else (BACK if row < 2 else FORWARD)
        in_band = in_straight_band(float(x))
        _, _, terminated, _, info = env.step(action)
        n_band += in_band
        slips_band += in_band and info["slipped"]
        n_off += not in_band
        assert in_band or not info["slipped"]
        x = info["position"][0]
        if terminated:
            env.reset()
            x = env.scene.current().grip[0]
    p = env.slip_prob
    assert n_band > 250 and n_off > 50, (n_band, n_off)
    assert abs(slips_band / n_band - p) < 4 * math.sqrt(p * (1 - p) / n_band), slips_band
    assert in_straight_band(0.4) and in_straight_band(0.36) and not in_straight_band(0.34)


def test_moves_beyond_the_lattice_leave_the_target(phys_det_env):
    env = phys_det_env
    for cell, action in [((3, 0), LEFT), ((3, 0), BACK), ((0, 3), FORWARD), ((1, 6), RIGHT)]:
        env.reset(seed=0, options={"cell": cell})
        _, reward, terminated, _, info = env.step(action)
        assert env.cell == cell and reward == 0.0 and not terminated and not info["collided"]
        np.testing.assert_allclose(info["position"][:2], cell_xy(*cell), atol=2e-3)


def test_revisit_keys_are_displacements_at_a_tenth_of_a_metre(phys_det_env):
    env = phys_det_env
    _, info = env.reset(seed=0)
    x0, y0, _ = info["position"]
    assert info["revisit_key"] == (0, 0)
    keys = {}
    for action in [FORWARD, FORWARD, RIGHT, RIGHT, RIGHT, FORWARD, LEFT, BACK]:
        _, _, _, _, info = env.step(action)
        x, y, _ = info["position"]
        assert info["revisit_key"] == (round((x - x0) / 0.1), round((y - y0) / 0.1))
        row, col = env.cell
        assert info["revisit_key"] == (3 - row, -col)  # one key per target cell
        keys[env.cell] = info["revisit_key"]
    assert len(set(keys.values())) == len(keys)
    assert revisit_key(0.34, -0.26) == (3, -3) and revisit_key(0.36, 0.04) == (4, 0)


def test_continuous_end_states_have_their_own_keys(phys_det_env):
    env = phys_det_env
    _, _, _, _, hit = play(env, [RIGHT, RIGHT])
    _, _, _, _, grasp = play(env, [FORWARD, FORWARD] + [RIGHT] * 6 + [BACK, BACK])
    assert hit["revisit_key"] == ("hit", 0, -1, RIGHT)
    assert grasp["grasped"] and grasp["revisit_key"] == ("grasp", 0, -6)


@pytest.mark.slow
def test_continuous_short_path_is_risky():
    """About 0.6 along the straight line (lattice: 0.634); the safe path about 1."""
    env = JacoGrasp(obs="vector")
    p_risky = success_rate(env, straight_line_policy(env), 200, seed=11)
    p_safe = success_rate(env, env.scripted_action, 200, seed=12)
    assert 0.45 < p_risky < 0.8, p_risky
    assert p_safe >= 0.97, p_safe
    env.close()


# ------------------------------------------------------------------ scripted policy, keys


@pytest.mark.parametrize("control", CONTROLS)
def test_scripted_policy_solves_nine_of_ten_seeds(control):
    env = TimeLimit(JacoGrasp(obs="vector", control=control), HORIZON)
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
