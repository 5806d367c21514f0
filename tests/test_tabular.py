"""Tests for dreamer_lvs.tabular: hand-computed updates, aggregation, learning at a small budget."""

from __future__ import annotations

import math

import numpy as np
import pytest

import worlds
from dreamer_lvs import tabular
from dreamer_lvs.config import default_presets, load_config
from dreamer_lvs.tabular import (
    SeedResult,
    TabularAgent,
    aggregate,
    final_performance,
    run_seed,
)
from worlds.grid import policy_return

DOWN, UP, LEFT, RIGHT = 0, 1, 2, 3
CORRIDOR = "######/#S..G#/######"  # start (1, 1), goal (4, 1): three steps right


def cliff_config(*overrides: str):
    return load_config(default_presets("cliff"), list(overrides))


def agent(method: str, num_states: int = 3, horizon: int = 4, **kwargs) -> TabularAgent:
    params = {"lr": 0.5, "epsilon": 0.0, "gamma": 1.0, "rng": np.random.default_rng(0)}
    params.update(kwargs)
    return TabularAgent(method, num_states, 2, horizon, **params)


# ------------------------------------------------------------------ hand-computed updates


def test_lvs_update_by_hand():
    # states 0 0 1, actions 0 0 1, rewards 1 0 1: G = [2, 1, 1]; last visits: 0 at t=1, 1 at t=2.
    # rv = [G0 - G1, 0, 0] = [1, 0, 0]; lv = [-, 1, 1]. Updates run backwards (t = 2, 1, 0):
    # t=2: Q_rv[1,1] = 0 + 0.5 (0 - 0) = 0;  Q_lv[1,1] = 0 + 0.5 (1 - 0) = 0.5
    # t=1: Q_rv[0,0] = 0 + 0.5 (0 - 0) = 0;  Q_lv[0,0] = 0 + 0.5 (1 - 0) = 0.5
    # t=0: Q_rv[0,0] = 0 + 0.5 (1 - 0) = 0.5; not a last visit: Q_lv untouched
    a = agent("lvs")
    a.update([0, 0, 1], [0, 0, 1], [1.0, 0.0, 1.0])
    np.testing.assert_allclose(a.q, [[0.5, 0], [0, 0], [0, 0]])
    np.testing.assert_allclose(a.q_lv, [[0.5, 0], [0, 0.5], [0, 0]])
    np.testing.assert_allclose(a.values(0, 0), [1.0, 0.0])
    # Second episode: states 0 2, actions 0 1, rewards 0 1: G = [1, 1], both last visits,
    # rv = [0, 0]; lv = [1, 1].
    # Q_rv[0,0] = 0.5 + 0.5 (0 - 0.5) = 0.25; Q_lv[0,0] = 0.5 + 0.5 (1 - 0.5) = 0.75
    # Q_lv[2,1] = 0 + 0.5 (1 - 0) = 0.5
    a.update([0, 2], [0, 1], [0.0, 1.0])
    np.testing.assert_allclose(a.q, [[0.25, 0], [0, 0], [0, 0]])
    np.testing.assert_allclose(a.q_lv, [[0.75, 0], [0, 0.5], [0, 0.5]])


def test_mc_update_by_hand():
    # states 0 0 1, actions 0 0 1, rewards 1 0 1: G = [2, 1, 1], backwards:
    # t=2: Q[1,1] = 0.5; t=1: Q[0,0] = 0.5 (1 - 0) = 0.5; t=0: Q[0,0] = 0.5 + 0.5 (2 - 0.5) = 1.25
    a = agent("mc")
    a.update([0, 0, 1], [0, 0, 1], [1.0, 0.0, 1.0])
    np.testing.assert_allclose(a.q, [[1.25, 0], [0, 0.5], [0, 0]])
    assert a.q_lv is None


def test_mc_update_discounted():
    # gamma 0.5, states 0 1, actions 1 1, rewards 0 1: G = [0.5, 1]; Q[0,1] = 0.25, Q[1,1] = 0.5
    a = agent("mc", gamma=0.5)
    a.update([0, 1], [1, 1], [0.0, 1.0])
    np.testing.assert_allclose(a.q, [[0, 0.25], [0, 0.5], [0, 0]])


def test_ta_table_indexes_by_time():
    # states 0 1 0, actions 1 0 1, rewards 0 0 1: G = [1, 1, 1];
    # entries (t, s, a) = (0, 0, 1), (1, 1, 0), (2, 0, 1) each become 0.5 * 1 = 0.5.
    a = agent("ta", horizon=4)
    assert a.q.shape == (5, 3, 2)
    a.update([0, 1, 0], [1, 0, 1], [0.0, 0.0, 1.0])
    expected = np.zeros((5, 3, 2))
    expected[0, 0, 1] = expected[1, 1, 0] = expected[2, 0, 1] = 0.5
    np.testing.assert_allclose(a.q, expected)
    np.testing.assert_allclose(a.values(0, 2), [0, 0.5])
    np.testing.assert_allclose(a.values(0, 1), [0, 0])
    policy = a.greedy_policy(3)
    assert policy.shape == (4, 3)
    assert policy[0, 0] == 1 and policy[1, 1] == 0 and policy[2, 0] == 1 and policy[3, 0] == 0


def test_greedy_and_act():
    a = agent("mc")
    a.q[0] = [0.0, 2.0]
    assert a.greedy(0, 0) == 1
    assert all(a.act(0, 0) == 1 for _ in range(20))  # epsilon 0: always greedy
    # Ties: greedy takes the first maximum, act picks among the tied ones at random.
    assert a.greedy(1, 0) == 0
    assert {a.act(1, 0) for _ in range(100)} == {0, 1}
    np.testing.assert_array_equal(a.greedy_policy(3), [1, 0, 0])


def test_unknown_method():
    with pytest.raises(ValueError, match="unknown tabular method 'dqn'"):
        agent("dqn")


def test_policy_return_time_dependent():
    model = worlds.make("cliff", layout=CORRIDOR).unwrapped.model()
    # Stationary "right": the goal after 3 steps.
    right = np.full(model.num_states, RIGHT)
    assert policy_return(model, right, 3) == pytest.approx(1.0)
    assert policy_return(model, right, 2) == 0.0
    # Time-dependent: bump into the west wall at t = 0, then right: the goal after 4 steps.
    timed = np.tile(right, (4, 1))
    timed[0] = LEFT
    assert policy_return(model, timed, 4) == pytest.approx(1.0)
    assert policy_return(model, timed[:3], 3) == 0.0


# ------------------------------------------------------------------- final and aggregate


def test_final_performance_uses_last_window():
    returns = [0.0, 0.0, 0.0, 1.0, 1.0]
    assert final_performance(returns, 2) == 1.0
    assert final_performance(returns, 3) == pytest.approx(2 / 3)
    assert final_performance(returns, 100) == pytest.approx(0.4)
    assert math.isnan(final_performance([], 10))


def test_run_seed_final_is_mean_of_last_window():
    cfg = cliff_config("tabular.episodes=200", "tabular.final_window=20")
    result = run_seed(cfg, "lvs", 1.0, seed=0)
    assert [e["episode"] for e in result.evals] == [50, 100, 150, 200]
    assert len(result.eval_returns) == 40  # 4 evaluations x 10 episodes
    last_two = (result.evals[-2]["mean_return"] + result.evals[-1]["mean_return"]) / 2
    assert result.final == pytest.approx(last_two)
    assert len(result.train_returns) == 200
    assert result.final_trap == result.evals[-1]["trap"]


def synthetic(seed: int, final: float, final_trap: bool = False, traps: int = 0) -> SeedResult:
    evals = [{"trap": True}] * traps + [{"trap": False}] * 2
    return SeedResult(
        "lvs", 0.9, seed, evals=evals, final=final, final_trap=final_trap, train_mean=final / 2
    )


def test_aggregate_maths():
    results = [synthetic(0, 0.2, final_trap=True, traps=3), synthetic(1, 0.6, traps=1)]
    row = aggregate("cliff", results)
    assert (row["env"], row["method"], row["gamma"], row["seeds"]) == ("cliff", "lvs", 0.9, 2)
    assert row["final_mean"] == pytest.approx(0.4)
    assert row["final_std"] == pytest.approx(0.2)  # population std; ddof=1 would be 0.2828
    assert row["cv"] == pytest.approx(0.5)
    assert row["train_mean"] == pytest.approx(0.2)
    assert row["final_trap_seeds"] == 1
    assert row["trap_evals"] == 4
    assert [p["seed"] for p in row["per_seed"]] == [0, 1]
    assert [p["final"] for p in row["per_seed"]] == [0.2, 0.6]
    assert [p["final_trap"] for p in row["per_seed"]] == [True, False]


def test_aggregate_three_seeds():
    row = aggregate("cliff", [synthetic(0, 0.5), synthetic(1, 1.0), synthetic(2, 0.0)])
    assert row["final_mean"] == pytest.approx(0.5)
    assert row["final_std"] == pytest.approx(0.408248290463863)  # sqrt(1/6)
    assert row["cv"] == pytest.approx(0.816496580927726)
    assert row["final_trap_seeds"] == 0 and row["trap_evals"] == 0


def test_aggregate_cv_none_when_mean_is_zero():
    row = aggregate("cliff", [synthetic(0, 0.0), synthetic(1, 0.0)])
    assert row["final_mean"] == 0.0 and row["final_std"] == 0.0
    assert row["cv"] is None


# ------------------------------------------------------------------------------ learning


def test_untrained_greedy_policy_scores_zero():
    """All-zero Q: greedy takes action 0 (down) everywhere, straight into the cliff."""
    cfg = cliff_config()
    env = worlds.make("cliff")
    model = env.unwrapped.model()
    fresh = TabularAgent("lvs", model.num_states, 4, 100, 0.05, 0.3, 1.0, np.random.default_rng(0))
    policy = fresh.greedy_policy(model.num_states)
    assert (policy == DOWN).all()
    assert policy_return(model, policy, 100) == 0.0
    record, returns = tabular.evaluate(cfg, env, model, fresh, 100, seed=0)
    assert returns == [0.0] * 10
    assert record["exact_return"] == 0.0 and record["mean_return"] == 0.0


# Measured at seed 0 with 600 episodes (lr 0.05, epsilon 0.3): mc 0.50, ta 0.44, lvs 0.81.
# An untrained greedy policy scores exactly 0 (test above).
@pytest.mark.parametrize("method, floor", [("mc", 0.3), ("ta", 0.25), ("lvs", 0.6)])
def test_each_method_learns_on_cliff(method, floor):
    cfg = cliff_config("tabular.episodes=600")
    result = run_seed(cfg, method, 1.0, seed=0)
    assert len(result.evals) == 12 and len(result.eval_returns) == 120
    assert result.final >= floor
    assert result.train_mean > 0.1
    assert all(0.0 <= e["exact_return"] <= 1.0 for e in result.evals)


@pytest.mark.parametrize("method", tabular.METHODS)
def test_run_seed_is_deterministic(method):
    cfg = cliff_config("tabular.episodes=150")
    first, second = run_seed(cfg, method, 1.0, seed=3), run_seed(cfg, method, 1.0, seed=3)
    assert first == second
    other = run_seed(cfg, method, 1.0, seed=4)
    assert other.train_returns != first.train_returns


def test_run_seed_respects_horizon_and_layout():
    cfg = cliff_config(
        "tabular.episodes=50", f"env.layout={CORRIDOR}", "env.horizon=2", "tabular.epsilon=0.0"
    )
    result = run_seed(cfg, "mc", 1.0, seed=0)
    # Two steps are too few to reach the goal three cells away: nothing can be earned.
    assert result.train_returns == [0.0] * 50
    assert result.final == 0.0
