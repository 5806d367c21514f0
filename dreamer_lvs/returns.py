"""Return maths as pure functions.

Shape legend: T time steps of one episode; H imagination horizon, N start states.
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from typing import NamedTuple

import numpy as np
import torch


class LVSplit(NamedTuple):
    """Targets of last-visit sampling for one episode.

    Attributes:
        rv: ``(T,)`` revisit targets, defined at every step (0 at a last visit at gamma 1).
        lv: ``(T,)`` last-visit targets; meaningful only where ``last`` is True (0 elsewhere).
        last: ``(T,)`` bool, True where step t is the last visit of its state.
        last_index: ``(T,)`` int, the time of the last visit of ``s_t`` (``>= t``).
    """

    rv: np.ndarray
    lv: np.ndarray
    last: np.ndarray
    last_index: np.ndarray


def discounted_returns(rewards: np.ndarray, discount: float = 1.0) -> np.ndarray:
    """``G_t = sum_{i >= t} discount^(i - t) r_i`` for one episode (no bootstrap).

    Args:
        rewards: ``(T,)`` reward of each step.
        discount: gamma in (0, 1].

    Returns:
        ``(T,)`` returns.
    """
    rewards = np.asarray(rewards, dtype=np.float64)  # (T,)
    out = np.zeros_like(rewards)
    acc = 0.0
    for t in range(len(rewards) - 1, -1, -1):
        acc = rewards[t] + discount * acc
        out[t] = acc
    return out


def last_visit_index(keys: Sequence[Hashable]) -> np.ndarray:
    """``(T,)`` int: for each t, the largest ``i >= t`` with ``keys[i] == keys[t]``."""
    last_seen: dict[Hashable, int] = {}
    out = np.empty(len(keys), dtype=np.int64)
    for t in range(len(keys) - 1, -1, -1):
        out[t] = last_seen.setdefault(keys[t], t)
    return out


def lvs_split(rewards: np.ndarray, keys: Sequence[Hashable], discount: float = 1.0) -> LVSplit:
    """Split each Monte Carlo return at the last visit of its state (paper Algorithm 1).

    With ``G_t`` the return from step t and ``t_lv(t)`` the last visit of ``s_t`` in the
    episode, Algorithm 1 (with its typo corrected: a step goes to the LV buffer when its
    state is **not** visited again later) gives

    - ``lv(t) = G_t`` where t is a last visit (``t_lv(t) == t``), and only there;
    - ``rv(t) = G_t - G_{t_lv(t)}`` for every t (0 at a last visit).

    At gamma = 1, ``rv(t)`` is the sum of the rewards from t up to (not including) the
    last visit, and ``rv(t) + lv(t_lv(t)) = G_t`` for every t (Theorem 3's split).

    Args:
        rewards: ``(T,)`` ``r_t`` received after the action at ``s_t``.
        keys: ``T`` hashable state keys ``s_0 .. s_{T-1}`` (the states actions were taken in).
        discount: gamma in (0, 1].

    Returns:
        :class:`LVSplit` of ``(T,)`` arrays.
    """
    rewards = np.asarray(rewards, dtype=np.float64)
    if len(keys) != len(rewards):
        raise ValueError(f"keys and rewards differ in length: {len(keys)} vs {len(rewards)}")
    returns = discounted_returns(rewards, discount)  # (T,)
    last_index = last_visit_index(keys)  # (T,)
    last = last_index == np.arange(len(rewards))  # (T,)
    rv = returns - returns[last_index]  # (T,)
    lv = np.where(last, returns, 0.0)  # (T,)
    return LVSplit(rv=rv, lv=lv, last=last, last_index=last_index)


def lambda_return(
    reward: torch.Tensor,
    cont: torch.Tensor,
    next_value: torch.Tensor,
    discount: float,
    lam: float,
) -> torch.Tensor:
    """TD(lambda) returns of an imagined trajectory, bootstrapped at its end.

    For states ``s_0 .. s_H``: ``R_t = r_{t+1} + discount * c_{t+1} * ((1 - lam) v(s_{t+1})
    + lam * R_{t+1})`` with ``R_H = v(s_H)``.

    Args:
        reward: ``(H, N)`` ``r_{t+1}``, the reward on arriving in ``s_{t+1}``.
        cont: ``(H, N)`` ``c_{t+1}``, 0 where ``s_{t+1}`` is terminal.
        next_value: ``(H, N)`` ``v(s_{t+1})``; its last row is the bootstrap ``v(s_H)``.
        discount: gamma.
        lam: lambda.

    Returns:
        ``(H, N)`` the returns ``R_0 .. R_{H-1}``.
    """
    if not (reward.shape == cont.shape == next_value.shape):
        raise ValueError(
            f"lambda_return: reward {tuple(reward.shape)}, cont {tuple(cont.shape)}, "
            f"next_value {tuple(next_value.shape)} must match"
        )
    out = []
    last = next_value[-1]  # (N,)
    for t in range(reward.shape[0] - 1, -1, -1):
        last = reward[t] + discount * cont[t] * ((1 - lam) * next_value[t] + lam * last)
        out.append(last)
    return torch.stack(out[::-1], 0)
