"""Tests for the grid worlds: Gymnasium conformance, dynamics, layouts and exact models.

Coordinates are ``(x, y)`` with row 0 at the top; actions are 0 down, 1 up, 2 left, 3 right.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from helpers import rollout

import worlds
from dreamer_lvs.traps import find_traps
from worlds.grid import (
    CliffWalking,
    default_layout,
    epsilon_soft_q,
    parse_layout,
    policy_return,
    value_iteration,
)

DOWN, UP, LEFT, RIGHT = 0, 1, 2, 3

# A 3x3 room with two slip cells: (1, 1) in a corner (up and left are walls) and (2, 2) in
# the middle (all four neighbours are floor). The goal is at (3, 3), the start at (1, 3).
SLIP_ROOM = "#####/#~..#/#.~.#/#S.G#/#####"

# A 1x4 corridor (start (1, 1), goal (4, 1)): three steps right.
CORRIDOR = "######/#S..G#/######"

# Risky shortcut vs safe detour. Start (1, 2), slip cell (2, 2), goal (3, 2), cliff below.
#   #####
#   #...#   <- detour: up, right, right, down (probability 1)
#   #S~G#   <- shortcut through the slip cell
#   #XXX#
#   #####
SHORTCUT = "#####/#...#/#S~G#/#XXX#/#####"

WORLDS = ("cliff", "gathering")
OBS_MODES = ("vector", "pixels")


def green_pixels(frame: np.ndarray) -> int:
    """Pixels of the items' green (20, 170, 60)."""
    r, g, b = frame[..., 0].astype(int), frame[..., 1].astype(int), frame[..., 2].astype(int)
    return int(((g > 120) & (r < 100) & (b < 120)).sum())


# ------------------------------------------------------------------ Gymnasium conformance


@pytest.mark.parametrize("obs", OBS_MODES)
@pytest.mark.parametrize("name", WORLDS)
def test_check_env(name, obs):
    env = worlds.make(name, obs=obs)
    check_env(env.unwrapped, skip_render_check=False)


@pytest.mark.parametrize("obs", OBS_MODES)
@pytest.mark.parametrize("name", WORLDS)
def test_observations_are_fresh_arrays(name, obs):
    """A caller may keep or modify an observation; later ones must not change with it."""
    env = worlds.make(name, obs=obs).unwrapped
    first, _ = env.reset(seed=0)
    pristine = first.copy()
    first[...] = 0
    again, _ = env.reset(seed=0)
    np.testing.assert_array_equal(again, pristine)


@pytest.mark.parametrize("obs", OBS_MODES)
@pytest.mark.parametrize("name", WORLDS)
def test_same_seed_same_trajectory(name, obs):
    actions = np.random.default_rng(123).integers(4, size=300)
    env_a, env_b = worlds.make(name, obs=obs), worlds.make(name, obs=obs)
    trace_a, trace_b = rollout(env_a, actions, seed=7), rollout(env_b, actions, seed=7)
    assert len(trace_a) == len(trace_b)
    for step_a, step_b in zip(trace_a, trace_b, strict=True):
        np.testing.assert_array_equal(step_a[0], step_b[0])
        assert step_a[1:] == step_b[1:]
    slips = sum(step[-1]["slipped"] for step in trace_a)
    assert slips > 0, "the action sequence never slipped: the seed was not exercised"


def test_different_seeds_differ():
    actions = np.random.default_rng(123).integers(4, size=300)
    keys = []
    for seed in (0, 1):
        trace = rollout(worlds.make("cliff"), actions, seed=seed)
        keys.append([step[-1]["revisit_key"] for step in trace])
    assert keys[0] != keys[1]


@pytest.mark.parametrize("name, shape", [("cliff", (2,)), ("gathering", (5,))])
def test_vector_observation_shape_and_dtype(name, shape):
    env = worlds.make(name, obs="vector")
    obs, _ = env.reset(seed=0)
    assert env.observation_space.shape == shape
    assert obs.shape == shape and obs.dtype == np.float32
    assert env.observation_space.contains(obs)
    obs, *_ = env.step(RIGHT)
    assert obs.shape == shape and obs.dtype == np.float32


def test_vector_observation_values():
    obs, _ = worlds.make("cliff").reset(seed=0)
    np.testing.assert_array_equal(obs, np.array([1.0, 5.0], np.float32))
    obs, _ = worlds.make("gathering").reset(seed=0)
    np.testing.assert_array_equal(obs, np.array([4.0, 3.0, 0.0, 0.0, 0.0], np.float32))


@pytest.mark.parametrize("name", WORLDS)
@pytest.mark.parametrize("size", [64, 32])
def test_pixel_observation_shape_and_dtype(name, size):
    kwargs = {} if size == 64 else {"image_size": size}
    env = worlds.make(name, obs="pixels", **kwargs)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.shape == (size, size, 3)
    assert obs.shape == (size, size, 3) and obs.dtype == np.uint8
    assert env.unwrapped.render().shape == (size, size, 3)


def test_pixel_frames_differ_between_positions():
    env = worlds.make("cliff", obs="pixels")
    start, _ = env.reset(seed=0)
    start = start.copy()
    moved, *_ = env.step(UP)  # (1, 5) -> (1, 4): the start cell is not slippery
    assert not np.array_equal(start, moved)


def test_collected_item_disappears_from_picture():
    env = worlds.make("gathering", obs="pixels", slip_prob=0.0)
    env.reset(seed=0)
    before, *_ = env.step(DOWN)  # (4, 4), all three items still there
    before = before.copy()
    _, reward, *_ = env.step(DOWN)  # (4, 5): collect the bottom item
    assert reward == 1.0
    after, *_ = env.step(UP)  # back to (4, 4)
    assert not np.array_equal(before, after)
    assert 0 < green_pixels(after) < green_pixels(before)


@pytest.mark.parametrize(
    "kwargs", [{"obs": "rgb"}, {"image_size": 4}, {"slip_prob": 1.5}, {"render_mode": "human"}]
)
def test_bad_constructor_arguments(kwargs):
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        CliffWalking(**kwargs)


# ------------------------------------------------------------------------------ slipping


def test_slip_frequency_within_statistical_bound():
    n, p_slip = 4000, 0.4
    env = worlds.make("cliff", layout=SLIP_ROOM).unwrapped
    env.reset(seed=0)
    counts: dict[tuple[int, int], int] = {}
    slipped = 0
    for _ in range(n):
        env.state = (2, 2)
        _, _, _, _, info = env.step(RIGHT)
        counts[info["position"]] = counts.get(info["position"], 0) + 1
        slipped += info["slipped"]
    # Intended move right: 1 - 0.4 + 0.4 / 4 = 0.7; each other direction 0.4 / 4 = 0.1.
    expected = {(3, 2): 0.7, (2, 3): 0.1, (2, 1): 0.1, (1, 2): 0.1}
    assert set(counts) == set(expected)
    for pos, p in expected.items():
        se = math.sqrt(p * (1 - p) / n)
        assert abs(counts[pos] / n - p) < 4 * se, (pos, counts[pos] / n)
    se = math.sqrt(p_slip * (1 - p_slip) / n)
    assert abs(slipped / n - p_slip) < 4 * se


def test_floor_cells_do_not_slip():
    env = worlds.make("cliff", layout=SLIP_ROOM).unwrapped
    env.reset(seed=0)
    for _ in range(200):
        env.state = (2, 1)
        _, _, _, _, info = env.step(RIGHT)
        assert info["position"] == (3, 1) and not info["slipped"]


def test_slip_prob_zero_is_deterministic():
    env = worlds.make("cliff", layout=SLIP_ROOM, slip_prob=0.0).unwrapped
    env.reset(seed=0)
    for _ in range(200):
        env.state = (2, 2)
        _, _, _, _, info = env.step(RIGHT)
        assert info["position"] == (3, 2) and not info["slipped"]


# --------------------------------------------------------------------------- exact model


@pytest.mark.parametrize("layout", [None, SLIP_ROOM, SHORTCUT])
@pytest.mark.parametrize("name", WORLDS)
def test_model_rows_sum_to_one_except_terminal(name, layout):
    kwargs = {} if layout is None else {"layout": layout}
    model = worlds.make(name, **kwargs).unwrapped.model()
    sums = model.P.sum(axis=2)  # (S, A)
    assert (model.P >= 0).all()
    np.testing.assert_allclose(sums[~model.terminal], 1.0)
    np.testing.assert_array_equal(sums[model.terminal], 0.0)


@pytest.mark.parametrize(
    "name, states, terminals",
    [
        ("cliff", 48, 9),  # 8 x 6 open cells; goal + 8 cliff cells
        ("gathering", 248, 59),  # 31 open cells x 2^3 flags; 4 dead cells x 8 + 27 all-taken
    ],
)
def test_default_model_size(name, states, terminals):
    model = worlds.make(name).unwrapped.model()
    assert model.num_states == states and model.num_actions == 4
    assert int(model.terminal.sum()) == terminals


def test_model_slip_cell_probabilities():
    model = worlds.make("cliff", layout=SLIP_ROOM).unwrapped.model()
    idx = model.index
    row = model.P[idx[(2, 2)], RIGHT]
    assert row[idx[(3, 2)]] == pytest.approx(0.7)
    for pos in [(2, 3), (2, 1), (1, 2)]:
        assert row[idx[pos]] == pytest.approx(0.1)
    # Corner (1, 1): up and left are walls, so their 0.1 each merge into staying.
    row = model.P[idx[(1, 1)], RIGHT]
    assert row[idx[(2, 1)]] == pytest.approx(0.7)
    assert row[idx[(1, 2)]] == pytest.approx(0.1)
    assert row[idx[(1, 1)]] == pytest.approx(0.2)
    row = model.P[idx[(1, 1)], UP]  # the intended move itself bumps: 0.7 + 0.1 stay
    assert row[idx[(1, 1)]] == pytest.approx(0.8)
    assert row[idx[(1, 2)]] == pytest.approx(0.1)
    assert row[idx[(2, 1)]] == pytest.approx(0.1)
    # A floor cell is deterministic.
    assert model.P[idx[(2, 1)], RIGHT, idx[(3, 1)]] == 1.0


def test_model_rewards():
    model = worlds.make("cliff", layout=SLIP_ROOM).unwrapped.model()
    idx = model.index
    assert model.R[idx[(2, 3)], RIGHT, idx[(3, 3)]] == 1.0  # into the goal
    assert model.expected_reward[idx[(2, 3)], RIGHT] == 1.0
    assert model.expected_reward[idx[(3, 2)], DOWN] == 1.0
    assert model.expected_reward[idx[(2, 2)], RIGHT] == pytest.approx(0.0)
    assert model.expected_reward[idx[(1, 3)], RIGHT] == 0.0
    assert model.terminal[idx[(3, 3)]] and not model.terminal[idx[(1, 3)]]
    assert model.start == idx[(1, 3)]


# ----------------------------------------------------------------------- rewards and ends


def test_cliff_goal_gives_one_and_terminates():
    env = worlds.make("cliff", slip_prob=0.0)
    env.reset(seed=0)
    results = [env.step(RIGHT) for _ in range(7)]  # (1, 5) -> (8, 5), the goal
    rewards = [r[1] for r in results]
    terminated = [r[2] for r in results]
    assert rewards == [0.0] * 6 + [1.0]
    assert terminated == [False] * 6 + [True]
    assert not any(r[3] for r in results)
    assert results[-1][4]["position"] == (8, 5)


def test_cliff_fall_gives_zero_and_terminates():
    env = worlds.make("cliff")
    env.reset(seed=0)
    _, reward, terminated, truncated, info = env.step(DOWN)  # (1, 5) -> (1, 6): cliff
    assert (reward, terminated, truncated) == (0.0, True, False)
    assert info["position"] == (1, 6)


def test_step_after_end_raises():
    env = worlds.make("cliff").unwrapped
    env.reset(seed=0)
    env.step(DOWN)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(RIGHT)


def test_gathering_items_once_and_all_three_terminate():
    env = worlds.make("gathering", slip_prob=0.0)
    _, info = env.reset(seed=0)
    assert info["revisit_key"] == (4, 3, 0, 0, 0)
    plan = [DOWN, DOWN, UP, DOWN] + [LEFT] * 3 + [UP] * 4 + [RIGHT] * 6
    rewards, terminated, keys = [], [], []
    for action in plan:
        _, reward, term, trunc, info = env.step(action)
        rewards.append(reward)
        terminated.append(term)
        keys.append(info["revisit_key"])
        assert not trunc
    # Items: (4, 5) at step 1, re-entered at step 3 (nothing), (1, 1) at step 10,
    # (7, 1) at step 16, which ends the episode.
    assert rewards == [0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1]
    assert terminated == [False] * 16 + [True]
    assert keys[1] == (4, 5, 0, 0, 1)
    assert keys[10] == (1, 1, 1, 0, 1)
    assert keys[-1] == (7, 1, 1, 1, 1)
    assert info["items_collected"] == 3


def test_gathering_dead_cell_terminates_without_reward():
    env = worlds.make("gathering", slip_prob=0.0)
    env.reset(seed=0)
    env.step(LEFT)  # (3, 3)
    _, reward, terminated, _, info = env.step(UP)  # (3, 2) is a dead cell
    assert (reward, terminated) == (0.0, True)
    assert info["items_collected"] == 0


@pytest.mark.parametrize(
    "name, horizon, kwargs",
    [("cliff", 100, {}), ("gathering", 150, {}), ("cliff", 7, {"horizon": 7})],
)
def test_truncated_exactly_at_horizon(name, horizon, kwargs):
    """Always left: bumps into the west wall forever (gathering: after three steps)."""
    env = worlds.make(name, **kwargs)
    assert env.spec.max_episode_steps == horizon
    env.reset(seed=0)
    for t in range(1, horizon + 1):
        _, reward, terminated, truncated, _ = env.step(LEFT)
        assert reward == 0.0 and not terminated
        assert truncated == (t == horizon), t


def test_negative_horizon_is_rejected():
    with pytest.raises(ValueError, match="horizon"):
        worlds.make("cliff", horizon=-1)


def test_info_fields():
    env = worlds.make("cliff")
    _, info = env.reset(seed=0)
    assert info["position"] == (1, 5)
    assert info["revisit_key"] == (1, 5)
    hash(info["revisit_key"])
    _, _, _, _, info = env.step(UP)
    assert info["position"] == (1, 4) and info["revisit_key"] == (1, 4)
    assert info["items_collected"] == 0 and info["slipped"] is False
    assert {(1, 4): "ok"}[info["revisit_key"]] == "ok"


def test_world_lookup():
    assert worlds.spec("cliff").id == "worlds/CliffWalking-v0"
    assert worlds.spec("worlds/Gathering-v0").short == "gathering"
    assert worlds.spec("CliffWalking-v0").horizon == 100
    with pytest.raises(ValueError, match="known: cliff, gathering"):
        worlds.spec("maze")


# ------------------------------------------------------------------------------ layouts


def test_layout_text_and_slash_forms_agree():
    rows = ["#####", "#S.G#", "#####"]
    assert parse_layout("#####\n#S.G#\n#####") == rows
    assert parse_layout("#####/#S.G#/#####") == rows
    assert parse_layout("#####\\n#S.G#\\n#####") == rows  # a literal backslash-n
    assert parse_layout("\n  #####\n  #S.G#  \n\n#####\n") == rows


def test_layout_from_file(tmp_path):
    path = tmp_path / "room.txt"
    path.write_text("#####\n#S~G#\n#XXX#\n#####\n")
    assert parse_layout(path) == ["#####", "#S~G#", "#XXX#", "#####"]
    env = worlds.make("cliff", layout=str(path)).unwrapped
    assert (env.width, env.height) == (5, 4)
    assert env.start_state == (1, 1)


def test_default_layout_is_the_shipped_file():
    rows = parse_layout(default_layout("cliff"))
    assert len(rows) == 8 and rows[5] == "#S~~~~~~G#"
    assert worlds.make("cliff").unwrapped.rows == rows


@pytest.mark.parametrize(
    "layout, message",
    [
        ("#####\n#S.Z#\n#####", r"unknown layout character.*'Z'"),
        ("#####/#S.Z#/#####", r"unknown layout character.*'Z'"),
        ("#####/#S.G/#####", r"rows differ in length"),
        ("######/#S.SG#/######", r"exactly one start 'S', found 2"),
        ("#####/#..G#/#####", r"exactly one start 'S', found 0"),
        ("#####/#S..#/#####", r"no reward"),
        ("", r"empty layout"),
    ],
)
def test_layout_errors(layout, message):
    with pytest.raises(ValueError, match=message):
        parse_layout(layout)


def test_layout_error_reaches_make():
    with pytest.raises(ValueError, match="no reward"):
        worlds.make("gathering", layout="#####/#S..#/#####")


def test_missing_layout_file(tmp_path):
    missing = tmp_path / "missing.txt"
    with pytest.raises(ValueError, match="missing.txt"):
        parse_layout(missing)


def test_layout_file_with_bad_content(tmp_path):
    path = tmp_path / "bad.txt"
    path.write_text("#####\n#S?G#\n#####\n")
    with pytest.raises(ValueError, match=r"unknown layout character.*'\?'"):
        parse_layout(path)


# ------------------------------------------------------------------------- planning


def test_value_iteration_corridor():
    model = worlds.make("cliff", layout=CORRIDOR).unwrapped.model()
    value, policy = value_iteration(model)
    cells = [(1, 1), (2, 1), (3, 1)]
    for pos in cells:
        assert value[model.index[pos]] == pytest.approx(1.0)
        assert policy[model.index[pos]] == RIGHT
    assert value[model.index[(4, 1)]] == 0.0  # terminal
    assert policy_return(model, policy, 3) == pytest.approx(1.0)
    assert policy_return(model, policy, 2) == 0.0  # three steps are needed


def test_value_iteration_prefers_safe_detour():
    model = worlds.make("cliff", layout=SHORTCUT).unwrapped.model()
    value, policy = value_iteration(model)
    idx = model.index
    # From the slip cell (2, 2) every action falls into the cliff with 0.4 / 4 = 0.1 (the
    # random move "down"); every other outcome (goal, detour cell above, start) has value 1.
    # Best action (right): 0.7 * 1 (goal) + 0.1 * 0 (cliff) + 0.1 * 1 (up) + 0.1 * 1 (left)
    # = 0.9. The detour is safe: value 1 from the start and every detour cell.
    assert value[idx[(2, 2)]] == pytest.approx(0.9)
    assert value[idx[(1, 2)]] == pytest.approx(1.0)
    for pos in [(1, 1), (2, 1), (3, 1)]:
        assert value[idx[pos]] == pytest.approx(1.0)
    assert policy[idx[(1, 2)]] == UP  # the detour, not RIGHT into the slip cell
    assert policy[idx[(1, 1)]] == RIGHT
    assert policy[idx[(2, 1)]] == RIGHT
    assert policy[idx[(3, 1)]] == DOWN
    assert policy_return(model, policy, 4) == pytest.approx(1.0)


def test_epsilon_soft_q_on_the_corridor_and_on_gathering():
    """Hand values on the corridor; on Gathering the best 0.3-soft policy still prefers the
    detour (left/right) over the slip cell below the start, and epsilon 0 is optimal."""
    model = worlds.make("cliff", layout=CORRIDOR).unwrapped.model()
    q = epsilon_soft_q(model, 0.5, horizon=1)  # one step left: only the goal move pays
    assert q[model.index[(3, 1)]].tolist() == [0.0, 0.0, 0.0, 1.0]
    # Two steps left, from (3, 1): V_1 = 0.5 * 1 + 0.5 * 0.25 = 0.625 wherever a move can
    # still reach the goal, so Q(stay in (3, 1)) = 0.625 and Q(right) = 1 (terminal).
    q = epsilon_soft_q(model, 0.5, horizon=2)
    assert q[model.index[(3, 1)]] == pytest.approx([0.625, 0.625, 0.0, 1.0])
    gathering = worlds.make("gathering").unwrapped.model()
    start = gathering.start
    assert epsilon_soft_q(gathering, 0.0, 150)[start].max() == pytest.approx(3.0)
    soft = epsilon_soft_q(gathering, 0.3, 150)[start]  # down, up, left, right
    assert soft[2] == pytest.approx(soft[3]) and soft[2] > soft[0] + 0.4
    assert soft.max() < epsilon_soft_q(gathering, 0.1, 150)[start].max() < 3.0


@pytest.mark.parametrize("name", WORLDS)
def test_default_worlds_optimal_policy(name):
    env = worlds.make(name)
    model = env.unwrapped.model()
    _, policy = value_iteration(model)
    success = policy_return(model, policy, env.spec.max_episode_steps)
    if name == "cliff":
        assert 0.99 <= success <= 1.0
    else:
        assert success == pytest.approx(3.0)
    report = find_traps(model.P, policy, model.terminal, model.start)
    assert not report.has_transient_trap
    assert report.traps == ()
