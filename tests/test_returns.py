"""Tests for dreamer_lvs.returns: Monte Carlo returns and the last-visit split, by hand."""

from __future__ import annotations

import numpy as np
import pytest

from dreamer_lvs.returns import discounted_returns, last_visit_index, lvs_split


def check_split(split, rv, lv, last, last_index):
    np.testing.assert_allclose(split.rv, rv, atol=1e-12)
    np.testing.assert_allclose(split.lv, lv, atol=1e-12)
    np.testing.assert_array_equal(split.last, last)
    np.testing.assert_array_equal(split.last_index, last_index)
    assert split.last.dtype == bool


# ------------------------------------------------------------------ discounted_returns


def test_discounted_returns_undiscounted():
    np.testing.assert_allclose(discounted_returns([0, 1, 0, 2]), [3, 3, 2, 2])


def test_discounted_returns_discounted():
    # G2 = 2; G1 = 0 + 0.9 * 2 = 1.8; G0 = 1 + 0.9 * 1.8 = 2.62
    np.testing.assert_allclose(discounted_returns([1, 0, 2], 0.9), [2.62, 1.8, 2.0])


def test_discounted_returns_empty():
    assert discounted_returns([]).shape == (0,)


# ------------------------------------------------------------------- last_visit_index


@pytest.mark.parametrize(
    "keys, expected",
    [
        (["A", "B", "A", "C", "B"], [2, 4, 2, 3, 4]),
        (["A", "A", "A"], [2, 2, 2]),
        (["A", "B", "C"], [0, 1, 2]),
        ([(1, 5), (2, 5), (1, 5, 0)], [0, 1, 2]),  # tuple keys; (1, 5) != (1, 5, 0)
        ([], []),
    ],
)
def test_last_visit_index(keys, expected):
    out = last_visit_index(keys)
    np.testing.assert_array_equal(out, expected)
    assert out.dtype == np.int64


# ---------------------------------------------------------------------------- lvs_split


def test_loop_then_goal():
    # s_0 = A, s_1 = B, back to A, then C, which reaches the goal (reward 1 on the last step).
    # G = [1, 1, 1, 1]; last visits: A at 2, B at 1, C at 3.
    split = lvs_split([0, 0, 0, 1], ["A", "B", "A", "C"])
    check_split(
        split,
        rv=[0, 0, 0, 0],  # rv(0) = G0 - G2 = 1 - 1
        lv=[0, 1, 1, 1],
        last=[False, True, True, True],
        last_index=[2, 1, 2, 3],
    )


def test_no_revisit_every_step_is_a_last_visit():
    # G = [3, 3, 2, 2]
    split = lvs_split([0, 1, 0, 2], ["A", "B", "C", "D"])
    check_split(split, rv=[0, 0, 0, 0], lv=[3, 3, 2, 2], last=[True] * 4, last_index=[0, 1, 2, 3])


def test_double_loop_with_rewards():
    # keys A B A B A C, rewards 1 0 0 2 0 1: G = [4, 3, 3, 3, 1, 1].
    # Last visits: A at 4, B at 3, C at 5.
    # rv(0) = G0 - G4 = 3, rv(1) = G1 - G3 = 0, rv(2) = G2 - G4 = 2, rv(3..5) = 0.
    split = lvs_split([1, 0, 0, 2, 0, 1], ["A", "B", "A", "B", "A", "C"])
    check_split(
        split,
        rv=[3, 0, 2, 0, 0, 0],
        lv=[0, 0, 0, 3, 1, 1],
        last=[False, False, False, True, True, True],
        last_index=[4, 3, 4, 3, 4, 5],
    )


def test_double_loop_through_one_state():
    # keys A B A C A, the goal reward at the end: G = [1] * 5.
    split = lvs_split([0, 0, 0, 0, 1], ["A", "B", "A", "C", "A"])
    check_split(
        split,
        rv=[0, 0, 0, 0, 0],
        lv=[0, 1, 0, 1, 1],
        last=[False, True, False, True, True],
        last_index=[4, 1, 4, 3, 4],
    )


def test_loop_cut_by_time_limit():
    # Truncated episode: the agent bumps into a wall at A until the time limit, no reward.
    split = lvs_split([0, 0, 0, 0], ["S", "A", "A", "A"])
    check_split(
        split,
        rv=[0, 0, 0, 0],
        lv=[0, 0, 0, 0],
        last=[True, False, False, True],
        last_index=[0, 3, 3, 3],
    )


def test_reward_then_loop_cut_by_time_limit():
    # Reward 1 on the first step, then an A <-> B loop until the time limit: G = [1, 0, 0, 0, 0].
    split = lvs_split([1, 0, 0, 0, 0], ["S", "A", "B", "A", "B"])
    check_split(
        split,
        rv=[0, 0, 0, 0, 0],
        lv=[1, 0, 0, 0, 0],
        last=[True, False, False, True, True],
        last_index=[0, 3, 4, 3, 4],
    )


def test_rewards_inside_a_loop():
    # Gathering-style: keys A B A C, rewards 0 1 0 1 -> G = [2, 2, 1, 1].
    # rv(0) = G0 - G2 = 2 - 1 = 1 (the item collected inside the loop); others are last visits.
    split = lvs_split([0, 1, 0, 1], ["A", "B", "A", "C"])
    check_split(
        split,
        rv=[1, 0, 0, 0],
        lv=[0, 2, 1, 1],
        last=[False, True, True, True],
        last_index=[2, 1, 2, 3],
    )


def test_discounted_split_follows_algorithm_1():
    # gamma 0.5, keys A B A C, rewards 0 1 0 1:
    # G3 = 1, G2 = 0 + 0.5 * 1 = 0.5, G1 = 1 + 0.5 * 0.5 = 1.25, G0 = 0 + 0.5 * 1.25 = 0.625.
    # rv(0) = G0 - G2 = 0.625 - 0.5 = 0.125 (each return discounted from its own start).
    split = lvs_split([0, 1, 0, 1], ["A", "B", "A", "C"], discount=0.5)
    check_split(
        split,
        rv=[0.125, 0, 0, 0],
        lv=[0, 1.25, 0.5, 1],
        last=[False, True, True, True],
        last_index=[2, 1, 2, 3],
    )


@pytest.mark.parametrize(
    "rewards, keys",
    [
        ([1, 0, 0, 2, 0, 1], ["A", "B", "A", "B", "A", "C"]),
        ([0, 1, 0, 1], ["A", "B", "A", "C"]),
        ([1, 1, 1, 0, 1, 0, 0, 1], [0, 1, 0, 2, 1, 3, 2, 0]),
    ],
)
def test_split_adds_up_to_the_return_at_gamma_one(rewards, keys):
    split = lvs_split(rewards, keys)
    total = split.rv + split.lv[split.last_index]
    np.testing.assert_allclose(total, discounted_returns(rewards))
    assert total[0] == sum(rewards)


def test_integer_state_keys():
    # As the tabular agent calls it: state indices as keys.
    split = lvs_split(np.array([1.0, 1.0, 0.0]), [3, 3, 7])  # G = [2, 1, 0]
    check_split(split, rv=[1, 0, 0], lv=[0, 1, 0], last=[False, True, True], last_index=[1, 1, 2])


def test_length_mismatch_raises():
    with pytest.raises(ValueError, match="differ in length: 3 vs 2"):
        lvs_split([0, 1], ["A", "B", "C"])


# ------------------------------------------------------------------ lambda-returns


def _lambda_oracle(rewards, conts, values, gamma, lam):
    """Written out by hand: R_t = r_{t+1} + g c_{t+1} ((1 - l) v_{t+1} + l R_{t+1}), R_H = v_H."""
    H = len(rewards)
    R = [0.0] * (H + 1)
    R[H] = values[H - 1]
    for t in reversed(range(H)):
        R[t] = rewards[t] + gamma * conts[t] * ((1 - lam) * values[t] + lam * R[t + 1])
    return R[:H]


def test_lambda_return_three_steps_by_hand():
    import torch

    from dreamer_lvs.returns import lambda_return

    reward = torch.tensor([[0.0], [1.0], [0.0]])
    cont = torch.tensor([[1.0], [1.0], [1.0]])
    value = torch.tensor([[0.5], [0.2], [2.0]])  # v(s1), v(s2), v(s3)
    # R2 = 0 + 0.9 * 2.0 = 1.8
    # R1 = 1 + 0.9 * (0.5 * 0.2 + 0.5 * 1.8) = 1.9
    # R0 = 0 + 0.9 * (0.5 * 0.5 + 0.5 * 1.9) = 1.08
    out = lambda_return(reward, cont, value, discount=0.9, lam=0.5)
    assert torch.allclose(out[:, 0], torch.tensor([1.08, 1.9, 1.8]))


def test_lambda_return_matches_oracle_with_terminal_and_edges():
    import numpy as np
    import torch

    from dreamer_lvs.returns import lambda_return

    rng = np.random.default_rng(0)
    H, N = 6, 5
    reward = rng.normal(size=(H, N))
    cont = (rng.random((H, N)) > 0.3).astype(float)
    value = rng.normal(size=(H, N))
    for gamma, lam in [(1.0, 0.95), (0.99, 0.0), (0.9, 1.0)]:
        out = lambda_return(
            torch.tensor(reward), torch.tensor(cont), torch.tensor(value), gamma, lam
        ).numpy()
        for n in range(N):
            expected = _lambda_oracle(reward[:, n], cont[:, n], value[:, n], gamma, lam)
            assert np.allclose(out[:, n], expected)
    # lam = 0: one-step TD targets; lam = 1 with no terminal: discounted sum plus bootstrap.
    ones = torch.ones(H, 1)
    td = lambda_return(torch.tensor(reward[:, :1]), ones, torch.tensor(value[:, :1]), 0.9, 0.0)
    assert np.allclose(td[:, 0].numpy(), reward[:, 0] + 0.9 * value[:, 0])
    mc = lambda_return(torch.tensor(reward[:, :1]), ones, torch.tensor(value[:, :1]), 1.0, 1.0)
    assert np.isclose(mc[0, 0].item(), reward[:, 0].sum() + value[-1, 0])


def test_lambda_return_shape_mismatch_is_an_error():
    import pytest
    import torch

    from dreamer_lvs.returns import lambda_return

    with pytest.raises(ValueError, match="must match"):
        lambda_return(torch.zeros(3, 2), torch.zeros(3, 2), torch.zeros(4, 2), 1.0, 0.95)
