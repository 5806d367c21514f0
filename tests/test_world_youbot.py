"""Tests for YouBot covering: Gymnasium conformance, drive, cells, rewards, scripted tour.

Actions are 0 turn left (+45 degrees), 1 turn right (-45 degrees), 2 forward (0.25 m).
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.registration import EnvSpec
from gymnasium.utils.env_checker import check_env
from gymnasium.wrappers import TimeLimit
from helpers import rollout

from worlds.youbot import FORWARD, LIMIT, TURN_LEFT, TURN_RIGHT, YoubotCover, cell_of

HORIZON = 200
SPEC = EnvSpec(
    "YoubotCoverTest-v0", entry_point="worlds.youbot:YoubotCover", max_episode_steps=HORIZON
)


@pytest.fixture
def make():
    """Build time-limited environments and close them all afterwards."""
    envs = []

    def build(**kwargs):
        env = TimeLimit(YoubotCover(**kwargs), HORIZON)
        envs.append(env)
        return env

    yield build
    for env in envs:
        env.close()


def scripted_episode(env, seed):
    """One episode of the scripted tour; returns (return, steps, last info, trace)."""
    obs, info = env.reset(seed=seed)
    trace = [(obs.copy(), 0.0, info)]
    total, steps = 0.0, 0
    terminated = truncated = False
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(env.unwrapped.scripted_action())
        total += reward
        steps += 1
        trace.append((obs.copy(), reward, info))
    return total, steps, info, trace


def turn_to(env, heading, info):
    """Turn left until the heading is ``heading`` degrees; return the rewards and last info."""
    rewards = []
    while info["position"][2] != heading:
        _, reward, _, _, info = env.step(TURN_LEFT)
        rewards.append(reward)
    return rewards, info


# ------------------------------------------------------------------ Gymnasium conformance


@pytest.mark.parametrize("obs", ["pixels", "vector"])
def test_check_env(obs):
    env = gym.make(SPEC, obs=obs)
    check_env(env.unwrapped, skip_render_check=False)
    env.close()


@pytest.mark.parametrize("obs", ["pixels", "vector"])
def test_same_seed_same_trajectory(make, obs):
    actions = np.random.default_rng(5).integers(3, size=250)
    trace_a = rollout(make(obs=obs), actions, seed=11)
    trace_b = rollout(make(obs=obs), actions, seed=11)
    assert len(trace_a) == len(trace_b)
    for step_a, step_b in zip(trace_a, trace_b, strict=True):
        np.testing.assert_array_equal(step_a[0], step_b[0])
        assert step_a[1:] == step_b[1:]


def test_different_seeds_differ(make):
    env = make(obs="vector")
    starts = {env.reset(seed=seed)[1]["position"] for seed in range(10)}
    assert len(starts) == 10


def test_start_randomness(make):
    env = make(obs="vector")
    headings = set()
    for seed in range(100):
        _, info = env.reset(seed=seed)
        x, y, heading = info["position"]
        assert abs(x + 1.0) <= 0.1 and abs(y + 0.75) <= 0.1
        assert info["cell"] == 0 and info["cells_covered"] == 0 and info["collisions"] == 0
        headings.add(heading)
    assert headings == {45.0 * k for k in range(8)}


def test_pixel_observation_shape_and_dtype(make):
    env = make()
    obs, _ = env.reset(seed=0)
    assert env.observation_space.shape == (64, 64, 4)
    assert obs.shape == (64, 64, 4) and obs.dtype == np.uint8
    assert env.observation_space.contains(obs)
    frame = env.render()
    assert frame.shape == (64, 64, 3) and frame.dtype == np.uint8
    np.testing.assert_array_equal(frame, obs[..., :3])
    assert frame.std() > 10, "the picture is blank"


@pytest.mark.parametrize("size, camera", [(32, "overhead"), (48, "onboard")])
def test_other_image_size_and_camera(make, size, camera):
    env = make(image_size=size, camera=camera)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.shape == (size, size, 4)
    assert obs.shape == (size, size, 4) and obs.dtype == np.uint8
    assert env.render().shape == (size, size, 3)
    moved, *_ = env.step(TURN_LEFT)
    assert not np.array_equal(obs[..., :3], moved[..., :3])


def test_vector_observation(make):
    env = make(obs="vector")
    obs, info = env.reset(seed=3)
    assert env.observation_space.shape == (10,)
    assert obs.shape == (10,) and obs.dtype == np.float32
    assert env.observation_space.contains(obs)
    x, y, heading = info["position"]
    expected = [x / 1.5, y / 1.5, math.cos(math.radians(heading)), math.sin(math.radians(heading))]
    np.testing.assert_allclose(obs, np.array(expected + [0.0] * 6, np.float32), atol=1e-6)
    obs, *_ = env.step(TURN_LEFT)
    np.testing.assert_array_equal(obs[4:], [1, 0, 0, 0, 0, 0])  # start cell covered
    assert env.render().shape == (64, 64, 3)


def test_observations_are_fresh_arrays(make):
    env = make()
    first, _ = env.reset(seed=0)
    pristine = first.copy()
    first[...] = 0
    np.testing.assert_array_equal(env.render(), pristine[..., :3])
    frame = env.render()
    frame[...] = 0
    np.testing.assert_array_equal(env.render(), pristine[..., :3])


def test_values_finite_and_in_space(make):
    env = make(obs="vector")
    trace = rollout(env, np.random.default_rng(0).integers(3, size=300), seed=0)
    for step in trace:
        assert env.observation_space.contains(step[0])
        assert np.isfinite(step[0]).all()
        assert all(math.isfinite(v) for v in step[-1]["position"])
        if len(step) == 5:
            assert math.isfinite(step[1])


def test_bad_arguments():
    for kwargs in ({"obs": "rgb"}, {"image_size": 8}, {"camera": "side"}, {"render_mode": "human"}):
        with pytest.raises(ValueError, match=next(iter(kwargs))):
            YoubotCover(**kwargs)
    env = YoubotCover(obs="vector")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(3)


def test_render_mode_none_and_close():
    env = YoubotCover(render_mode=None)
    obs, _ = env.reset(seed=0)
    assert env.render() is None and obs.shape == (64, 64, 4)
    assert env.scene._renderer is not None
    env.close()
    assert env.scene._renderer is None
    env.close()  # closing twice is harmless


# --------------------------------------------------------------------- episode end


def test_turning_only_truncates_at_horizon(make):
    env = make(obs="vector")
    env.reset(seed=0)
    for t in range(1, HORIZON + 1):
        _, reward, terminated, truncated, info = env.step(TURN_RIGHT)
        assert reward == (1.0 if t == 1 else 0.0)
        assert not terminated
        assert truncated == (t == HORIZON)
    assert info["cells_covered"] == 1 and info["collisions"] == 0


def test_covering_all_cells_terminates(make):
    env = make(obs="vector")
    total, steps, info, trace = scripted_episode(env, seed=0)
    assert steps < HORIZON and info["cells_covered"] == 6
    assert [i["cells_covered"] == 6 for _, _, i in trace[1:]].count(True) == 1
    with pytest.raises(RuntimeError):
        env.step(TURN_LEFT)


# ------------------------------------------------------------------------------ rewards


def test_plus_one_once_per_cell(make):
    env = make(obs="vector")
    total, _, _, trace = scripted_episode(env, seed=1)
    assert total == 6.0
    assert trace[1][1] == 1.0  # the start cell pays on the first step
    seen = set()
    for (_, _, before), (_, reward, info) in zip(trace, trace[1:], strict=False):
        new = info["cell"] not in seen
        seen.add(info["cell"])
        assert reward == (1.0 if new else 0.0)
        assert info["cells_covered"] == len(seen) == before["cells_covered"] + new
    assert seen == set(range(6))


def test_collision_penalty_and_blocked_move_keeps_pose(make):
    env = make()
    obs, info = env.reset(seed=2)
    rewards, info = turn_to(env, 180.0, info)  # face the west wall
    obs = env.render()
    blocked = 0
    for _ in range(4):
        before = info
        new_obs, reward, _, _, info = env.step(FORWARD)
        first = before["cells_covered"] == 0  # the start cell pays on the first step
        if info["position"] == before["position"]:  # blocked
            blocked += 1
            assert reward == pytest.approx((1.0 if first else 0.0) - 0.1)
            assert info["revisit_key"] == before["revisit_key"]
            np.testing.assert_array_equal(new_obs[..., :3], obs)
        else:
            assert info["position"][0] == pytest.approx(before["position"][0] - 0.25)
            assert reward == (1.0 if first else 0.0)
            assert blocked == 0, "moved after being blocked"
        assert info["collisions"] == blocked
        rewards.append(reward)
        obs = new_obs[..., :3]
    assert blocked >= 3
    assert info["position"][0] - 0.25 < -LIMIT
    assert sum(rewards) == pytest.approx(1.0 - 0.1 * blocked)


def test_fourth_channel_counts_covered_cells(make):
    env = make()
    total, _, _, trace = scripted_episode(env, seed=4)
    assert total == 6.0
    for obs, _, info in trace:
        channel = obs[..., 3]
        assert (channel == round(255 * info["cells_covered"] / 6)).all()
    assert (trace[0][0][..., 3] == 0).all() and (trace[-1][0][..., 3] == 255).all()


def test_scripted_policy_reaches_max_return(make):
    env = make(obs="vector")
    results = [scripted_episode(env, seed) for seed in range(10)]
    solved = sum(r[0] == YoubotCover.max_return for r in results)
    assert solved >= 9, [r[0] for r in results]
    assert all(r[2]["collisions"] == 0 for r in results)


# -------------------------------------------------------------------------- revisit key


def test_revisit_key_precision(make):
    env = make(obs="vector")
    trace = rollout(env, np.random.default_rng(1).integers(3, size=300), seed=6)
    for step in trace:
        info = step[-1]
        x, y, heading = info["position"]
        pose = (round(x / 0.1), round(y / 0.1), round(heading / 10) % 36)
        assert info["revisit_key"][:3] == pose
        assert bin(info["revisit_key"][3]).count("1") == info["cells_covered"]
        assert 0.0 <= heading < 360.0 and heading % 45 == 0
        assert abs(x) <= LIMIT + 1e-9 and abs(y) <= LIMIT + 1e-9
        assert info["cell"] == cell_of(x, y)


def test_returning_to_a_pose_reproduces_its_key(make):
    env = make(obs="vector")
    _, start = env.reset(seed=8)
    _, info = turn_to(env, 45.0, start)  # diagonal, into the room
    here = info
    for _ in range(8):
        *_, info = env.step(TURN_LEFT)
    assert info["position"] == here["position"]
    assert info["revisit_key"][:3] == here["revisit_key"][:3]
    *_, ahead = env.step(FORWARD)
    x0, y0, _ = here["position"]
    x1, y1, _ = ahead["position"]
    assert math.hypot(x1 - x0, y1 - y0) == pytest.approx(0.25)
    assert ahead["revisit_key"][:2] != here["revisit_key"][:2]
    for _ in range(4):
        *_, info = env.step(TURN_LEFT)
    assert info["revisit_key"][2] == (here["revisit_key"][2] + 18) % 36  # 180 degrees
    *_, back = env.step(FORWARD)
    assert back["position"][:2] == here["position"][:2]  # bit for bit: lattice poses
    assert back["revisit_key"][:2] == here["revisit_key"][:2]


def test_the_same_pose_with_more_cells_covered_is_another_state(make):
    env = make(obs="vector")
    _, start = env.reset(seed=8)
    _, here = turn_to(env, 45.0, start)  # diagonal, into the room
    *_, here = env.step(TURN_LEFT)
    *_, here = env.step(TURN_RIGHT)  # the start cell is covered now
    forward = 0
    info = here
    while info["cells_covered"] == here["cells_covered"]:  # drive into the next cell
        *_, info = env.step(FORWARD)
        forward += 1
        assert info["collisions"] == 0 and forward < 20
    for action in [TURN_LEFT] * 4 + [FORWARD] * forward + [TURN_LEFT] * 4:  # and back
        *_, info = env.step(action)
    assert info["position"] == here["position"]
    assert info["revisit_key"][:3] == here["revisit_key"][:3]
    assert info["revisit_key"] != here["revisit_key"]  # one more cell covered
