"""Conformance over every registered world, built through the registry (worlds.make)."""

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import worlds

NAMES = [w.short for w in worlds.WORLDS]


@pytest.fixture(autouse=True)
def _cwd(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # ViZDoom writes a _vizdoom folder into the working directory


def test_every_world_is_registered_once():
    ids = [w.id for w in worlds.WORLDS]
    assert len(set(ids)) == len(ids) and len(set(NAMES)) == len(NAMES)
    for world in worlds.WORLDS:
        assert world.id in gym.registry
        assert gym.registry[world.id].max_episode_steps == world.horizon
        assert worlds.spec(world.short) is world


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("obs", ["pixels", "vector"])
def test_check_env_through_registry(name, obs):
    env = worlds.make(name, obs=obs)
    try:
        check_env(env.unwrapped, skip_render_check=True)
    finally:
        env.close()


@pytest.mark.parametrize("name", NAMES)
def test_pixels_default_64_uint8_and_finite_vectors(name):
    env = worlds.make(name, obs="pixels")
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.uint8 and obs.shape[:2] == (64, 64) and obs.shape[2] in (3, 4)
    assert hash(info["revisit_key"]) is not None and "position" in info
    env.close()
    env = worlds.make(name, obs="vector")
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.ndim == 1 and np.all(np.isfinite(obs))
    env.close()


@pytest.mark.parametrize("name", NAMES)
def test_same_seed_same_rollout(name):
    def rollout():
        env = worlds.make(name, obs="pixels")
        obs, _ = env.reset(seed=3)
        frames, rewards = [obs], []
        rng = np.random.default_rng(0)
        for _ in range(20):
            obs, r, term, trunc, _ = env.step(int(rng.integers(env.action_space.n)))
            frames.append(obs)
            rewards.append(r)
            if term or trunc:
                break
        env.close()
        return np.stack(frames), rewards

    (f1, r1), (f2, r2) = rollout(), rollout()
    assert np.array_equal(f1, f2) and r1 == r2


@pytest.mark.parametrize("name", NAMES)
def test_short_horizon_truncates(name):
    env = worlds.make(name, obs="vector", horizon=3)
    env.reset(seed=0)
    turn = {"doom": 1, "youbot": 0}.get(name)  # turning in place never ends these worlds
    outcomes = []
    for _ in range(3):
        action = turn if turn is not None else 1
        _, _, term, trunc, _ = env.step(action)
        outcomes.append((term, trunc))
        if term or trunc:
            break
    env.close()
    if turn is not None:
        assert outcomes == [(False, False), (False, False), (False, True)]
    else:
        assert outcomes[-1][0] or outcomes[-1][1]


def test_gymnasium_make_needs_no_import_of_worlds(tmp_path):
    """The install registers the worlds with Gymnasium (``dreamer_lvs_worlds.pth``), so a
    fresh interpreter makes a world by id alone, from any folder."""
    code = (
        "import gymnasium as g; g.make('worlds/YoubotCover-v0'); g.make('worlds/CliffWalking-v0')"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr[-2000:]
