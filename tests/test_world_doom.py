"""Tests for the ViZDoom navigation world: conformance, seeding, episode ends, revisit keys.

Actions are 0 forward, 1 turn left, 2 turn right. The player starts at (128, 64) facing east,
down the red corridor (the dead zone); the target is at (896, 64), round the safe detour.
Every test seeds its episodes, so the engine's randomness (the guards' fire) is fixed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.wrappers import TimeLimit

from worlds.doom import (
    DEAD_ZONE,
    FORWARD,
    TURN_LEFT,
    TURN_RIGHT,
    DoomNavigation,
    map_regions,
    map_things,
    paint_textmap,
    revisit_key,
)

HORIZON = 300
INTO_DEAD_ZONE = [FORWARD] * 12  # from the start: about x = 400, in view of the guards


@pytest.fixture(autouse=True)
def _in_tmp_path(monkeypatch, tmp_path):
    """ViZDoom makes an empty ``_vizdoom`` folder in the working directory: keep it out."""
    monkeypatch.chdir(tmp_path)


def make(**kwargs) -> TimeLimit:
    return TimeLimit(DoomNavigation(**kwargs), HORIZON)


@pytest.fixture(scope="module")
def vector_env():
    env = make(obs="vector")
    yield env
    env.close()


@pytest.fixture(scope="module")
def pixel_env():
    env = make()
    yield env
    env.close()


def rollout(env, seed, actions):
    """Play ``actions`` from ``reset(seed=seed)`` until they run out or the episode ends."""
    obs, info = env.reset(seed=seed)
    trace = [(obs, info)]
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(action)
        trace.append((obs, reward, terminated, truncated, info))
        if terminated or truncated:
            break
    return trace


def same_trace(a, b) -> bool:
    return len(a) == len(b) and all(
        np.array_equal(x[0], y[0]) and x[1:] == y[1:] for x, y in zip(a, b, strict=True)
    )


def scripted_episode(env, seed):
    obs, info = env.reset(seed=seed)
    steps = [(0.0, False, False, info)]
    while not (steps[-1][1] or steps[-1][2]):
        _, reward, terminated, truncated, info = env.step(env.unwrapped.scripted_action())
        steps.append((reward, terminated, truncated, info))
    return steps


# ------------------------------------------------------------------ Gymnasium conformance


@pytest.mark.parametrize("obs", ["pixels", "vector"])
def test_check_env(obs):
    env = DoomNavigation(obs=obs)
    try:
        check_env(env, skip_render_check=True)
    finally:
        env.close()


@pytest.mark.parametrize(
    "obs, size, shape, dtype, resolution",
    [
        ("pixels", 64, (64, 64, 3), np.uint8, (160, 120)),
        ("pixels", 32, (32, 32, 3), np.uint8, (160, 120)),
        ("pixels", 128, (128, 128, 3), np.uint8, (200, 150)),
        ("vector", 64, (5,), np.float32, (160, 120)),
    ],
)
def test_observations(obs, size, shape, dtype, resolution):
    env = make(obs=obs, image_size=size)
    try:
        assert env.unwrapped.resolution == resolution
        assert env.observation_space.shape == shape and env.observation_space.dtype == dtype
        trace = rollout(env, 0, [FORWARD] * 4 + [TURN_LEFT, TURN_RIGHT, TURN_RIGHT])
        for step in trace:
            ob = step[0]
            assert ob.shape == shape and ob.dtype == dtype
            assert env.observation_space.contains(ob)
            assert np.all(np.isfinite(ob))
            info = step[-1]
            assert all(isinstance(v, float) and np.isfinite(v) for v in info["position"])
        frame = env.render()
        assert frame.shape == (size, size, 3) and frame.dtype == np.uint8
        assert frame.std() > 5  # a picture, not a blank
        if obs == "vector":  # x, y normalised; heading (cos, sin); health
            x, y, c, s, h = trace[0][0]
            assert (x, y, h) == pytest.approx((0.125, 64 / 448, 1.0))
            assert (c, s) == pytest.approx((1.0, 0.0))
    finally:
        env.close()


def test_bad_arguments_and_calls():
    for kwargs in (
        {"obs": "rgb"},
        {"image_size": 4},
        {"render_mode": "human"},
        {"frame_skip": 0},
        {"turn_degrees": 25.0},
    ):
        with pytest.raises(ValueError):
            DoomNavigation(**kwargs)
    env = DoomNavigation(obs="vector")
    try:
        with pytest.raises(RuntimeError):
            env.step(FORWARD)  # before reset
        env.reset(seed=0)
        with pytest.raises(ValueError):
            env.step(3)
    finally:
        env.close()


def test_close_releases_the_engine_and_reset_restarts_it():
    env = DoomNavigation(obs="vector")
    first = rollout(env, 3, [FORWARD] * 5)
    folder = Path(env.game.get_doom_scenario_path()).parent
    assert folder.is_dir()
    env.close()
    assert env.game is None and not folder.exists()
    env.close()  # twice is fine
    assert same_trace(rollout(env, 3, [FORWARD] * 5), first)
    env.close()


# ------------------------------------------------------------------ seeding


def test_same_seed_same_trajectory(pixel_env):
    """The guards' fire is the only randomness; a seed fixes it, across engines too."""
    rng = np.random.default_rng(0)
    actions = INTO_DEAD_ZONE + [int(a) for a in rng.integers(0, 3, 60)]
    a = rollout(pixel_env, 7, actions)
    b = rollout(pixel_env, 7, actions)
    assert any(step[-1]["health"] < 100 for step in a)  # the guards did shoot
    assert same_trace(a, b)
    other = make()
    try:
        assert same_trace(rollout(other, 7, actions), a)
    finally:
        other.close()
    healths = [[s[-1]["health"] for s in rollout(pixel_env, seed, actions)] for seed in range(4)]
    assert any(h != healths[0] for h in healths[1:])  # and different seeds differ


def test_unseeded_resets_follow_the_first_seed(vector_env):
    def two_episodes():
        first = rollout(vector_env, 11, INTO_DEAD_ZONE + [TURN_LEFT] * 40)
        obs, info = vector_env.reset()
        second = [(obs, info)]
        for _ in range(50):
            obs, reward, terminated, truncated, info = vector_env.step(TURN_LEFT)
            second.append((obs, reward, terminated, truncated, info))
            if terminated or truncated:
                break
        return first, second

    assert all(same_trace(x, y) for x, y in zip(two_episodes(), two_episodes(), strict=True))


# ------------------------------------------------------------------ episode ends


def test_turning_in_place_is_truncated_exactly_at_the_horizon(vector_env):
    vector_env.reset(seed=0)
    for t in range(1, HORIZON + 1):
        _, reward, terminated, truncated, info = vector_env.step(TURN_LEFT)
        assert reward == 0.0 and not terminated
        assert truncated == (t == HORIZON)
    assert info["health"] == 100.0  # the start room is out of the guards' view


def test_reaching_the_target_terminates_with_reward_one(vector_env):
    for seed in range(3):
        steps = scripted_episode(vector_env, seed)
        rewards = [s[0] for s in steps]
        assert rewards[-1] == 1.0 and sum(rewards) == 1.0
        assert steps[-1][1] and not steps[-1][2]
        assert len(steps) - 1 < 100  # about 65 steps, well inside the horizon
        # The safe route: never in the corridor, never hit.
        assert all(not s[-1]["in_dead_zone"] and s[-1]["health"] == 100.0 for s in steps)
        x, y, _ = steps[-1][-1]["position"]
        assert np.hypot(x - 896.0, y - 64.0) <= 64.0
    with pytest.raises(RuntimeError):
        vector_env.step(FORWARD)  # after the episode ended


def test_dying_in_the_dead_zone_terminates_with_reward_zero(pixel_env):
    trace = rollout(pixel_env, 0, INTO_DEAD_ZONE + [TURN_LEFT] * (HORIZON - 12))
    obs, reward, terminated, truncated, info = trace[-1]
    assert terminated and not truncated and reward == 0.0
    assert len(trace) - 1 < HORIZON
    assert sum(step[1] for step in trace[1:]) == 0.0
    assert info["health"] <= 0 and info["in_dead_zone"]
    x0, y0, x1, y1 = DEAD_ZONE
    assert x0 <= info["position"][0] <= x1 and y0 <= info["position"][1] <= y1
    red, green = obs[..., 0].mean(), obs[..., 1].mean()
    assert red > 2 * green  # the death frame is tinted red


def test_walking_straight_through_is_risky_and_the_detour_is_not(vector_env):
    outcomes = []
    for seed in range(6):
        trace = rollout(vector_env, seed, [FORWARD] * 60)
        outcomes.append(trace[-1][1])
        assert trace[-1][2]  # every straight walk ends: at the target or dead
    assert 0.0 < sum(outcomes) < len(outcomes)  # seeds 0-5: some die, some get through


# ------------------------------------------------------------------ revisit keys


def test_revisit_key_precision():
    base = revisit_key(100.0, 200.0, 40.0)
    assert base == (5, 10, 2)
    for x, y, angle in [(109.9, 190.1, 49.9), (90.1, 209.9, 30.1)]:
        assert revisit_key(x, y, angle) == base  # same 20-unit cell, same 20-degree bucket
    for x, y, angle in [(110.1, 200.0, 40.0), (100.0, 189.9, 40.0), (100.0, 200.0, 50.1)]:
        assert revisit_key(x, y, angle) != base
    assert revisit_key(0.0, 0.0, 355.0) == revisit_key(0.0, 0.0, 5.0)  # 360 wraps to 0
    assert revisit_key(0.0, 0.0, 350.1)[2] == 0 and revisit_key(0.0, 0.0, 349.9)[2] == 17


def test_one_turn_is_one_angle_bucket(vector_env):
    """Headings stay on the 20-degree lattice: 18 turns come back to the start's key."""
    trace = rollout(vector_env, 0, [TURN_LEFT] * 18 + [TURN_RIGHT] * 3)
    keys = [step[-1]["revisit_key"] for step in trace]
    for step in trace:
        assert step[-1]["revisit_key"] == revisit_key(*step[-1]["position"])
    assert [k[2] for k in keys[:19]] == [i % 18 for i in range(19)]
    assert [k[2] for k in keys[19:]] == [17, 16, 15]
    assert len({k[:2] for k in keys}) == 1  # turning in place does not move
    assert keys[18] == keys[0]  # a revisit


# ------------------------------------------------------------------ the map


def test_textmap_is_well_formed():
    text = paint_textmap(map_regions(), map_things())
    assert text.startswith('namespace = "zdoom";')
    assert text.count("thing {") == 7  # the player start and six guards
    assert text.count("type = 30001;") == 6
    sectors = text.count("sector {")
    sector_refs = [int(part.split(";")[0]) for part in text.split("sidedef { sector = ")[1:]]
    assert sector_refs and max(sector_refs) < sectors
    sidedefs, vertices = text.count("sidedef {"), text.count("vertex {")
    for line in (ln for ln in text.splitlines() if ln.startswith("linedef")):
        fields = dict(f.strip().split(" = ") for f in line[9:-1].split(";") if "=" in f)
        assert int(fields["v1"]) < vertices and int(fields["v2"]) < vertices
        assert int(fields["sidefront"]) < sidedefs
        assert ("sideback" in fields) == ("twosided" in fields)
