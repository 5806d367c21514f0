"""Tabular Monte Carlo control on the grid worlds (paper Section VI-B3, Table III).

Three methods, all every-visit Monte Carlo with epsilon-greedy exploration, a constant
step size and one update when each episode ends:

- ``mc``: vanilla, ``Q(s, a)`` on the position state.
- ``ta``: time-awareness (Pardo et al. 2018), ``Q(s, t, a)``; the timeout is then terminal.
- ``lvs``: last-visit sampling, ``Q_rv(s, a) + Q_lv(s, a)`` (Algorithm 1, typo corrected).

Greedy evaluation episodes run every ``eval_every`` training episodes; the final
performance of a seed is the mean return of its last ``final_window`` greedy evaluation
episodes (the definition used everywhere in the project).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

import worlds
from dreamer_lvs import envs
from dreamer_lvs.config import Config  # noqa: F401
from dreamer_lvs.returns import discounted_returns, lvs_split
from dreamer_lvs.traps import detect_cycle, find_traps
from worlds.grid import GridModel, policy_return

METHODS = ("mc", "ta", "lvs")


class TabularAgent:
    """Q tables of one method; ``(S, A)`` for mc/lvs, ``(H + 1, S, A)`` for ta."""

    def __init__(
        self,
        method: str,
        num_states: int,
        num_actions: int,
        horizon: int,
        lr: float,
        epsilon: float,
        gamma: float,
        rng: np.random.Generator,
    ):
        if method not in METHODS:
            raise ValueError(f"unknown tabular method '{method}' (known: {', '.join(METHODS)})")
        self.method, self.lr, self.epsilon, self.gamma, self.rng = method, lr, epsilon, gamma, rng
        self.num_actions = num_actions
        shape = (
            (horizon + 1, num_states, num_actions) if method == "ta" else (num_states, num_actions)
        )
        self.q = np.zeros(shape)  # mc, ta: Q; lvs: Q_rv
        self.q_lv = np.zeros(shape) if method == "lvs" else None

    def values(self, state: int, t: int) -> np.ndarray:
        """``(A,)`` action values the agent acts on."""
        if self.method == "ta":
            return self.q[t, state]
        if self.method == "lvs":
            return self.q[state] + self.q_lv[state]
        return self.q[state]

    def act(self, state: int, t: int) -> int:
        """Epsilon-greedy action (ties among greedy actions broken at random)."""
        if self.rng.random() < self.epsilon:
            return int(self.rng.integers(self.num_actions))
        values = self.values(state, t)
        best = np.flatnonzero(values == values.max())
        return int(best[0] if best.size == 1 else self.rng.choice(best))

    def greedy(self, state: int, t: int) -> int:
        """Deterministic greedy action (first maximum): what evaluation and trap analysis use."""
        return int(np.argmax(self.values(state, t)))

    def greedy_policy(self, num_states: int) -> np.ndarray:
        """``(S,)`` greedy action per state (mc, lvs) or ``(H, S)`` per time step (ta)."""
        if self.method == "ta":
            return self.q[:-1].argmax(axis=-1)
        return np.array([self.greedy(s, 0) for s in range(num_states)])

    def update(self, states: list[int], actions: list[int], rewards: list[float]) -> None:
        """Every-visit Monte Carlo update at the end of an episode."""
        T = len(rewards)
        s, a = np.asarray(states), np.asarray(actions)
        if self.method == "lvs":
            split = lvs_split(np.asarray(rewards), states, self.gamma)
            for t in range(T - 1, -1, -1):
                self.q[s[t], a[t]] += self.lr * (split.rv[t] - self.q[s[t], a[t]])
                if split.last[t]:
                    self.q_lv[s[t], a[t]] += self.lr * (split.lv[t] - self.q_lv[s[t], a[t]])
            return
        returns = discounted_returns(np.asarray(rewards), self.gamma)
        for t in range(T - 1, -1, -1):
            idx = (t, s[t], a[t]) if self.method == "ta" else (s[t], a[t])
            self.q[idx] += self.lr * (returns[t] - self.q[idx])


def make_env(cfg: Config, obs: str = "vector"):
    """The configured grid world (tabular agents see the vector observation)."""
    return envs.make_env(cfg, obs)


def run_episode(env, model: GridModel, agent: TabularAgent, greedy: bool, seed: int | None):
    """One episode; returns ``(states, actions, rewards, keys, truncated)``."""
    _, info = env.reset(seed=seed)
    key = info["revisit_key"]
    states, actions, rewards, keys = [], [], [], [key]
    t = 0
    while True:
        state = model.index[key]
        action = agent.greedy(state, t) if greedy else agent.act(state, t)
        _, reward, terminated, truncated, info = env.step(action)
        key = info["revisit_key"]
        states.append(state)
        actions.append(action)
        rewards.append(float(reward))
        keys.append(key)
        t += 1
        if terminated or truncated:
            return states, actions, rewards, keys, bool(truncated and not terminated)


@dataclass
class SeedResult:
    """Everything one (method, gamma, seed) run measured."""

    method: str
    gamma: float
    seed: int
    evals: list[dict] = field(default_factory=list)
    eval_returns: list[float] = field(default_factory=list)
    train_returns: list[float] = field(default_factory=list)
    final: float = 0.0
    final_trap: bool = False
    train_mean: float = 0.0
    policy: list = field(default_factory=list)
    final_trap_states: list[int] = field(default_factory=list)

    @property
    def trap_evals(self) -> int:
        return sum(e["trap"] for e in self.evals)


def evaluate(
    cfg: Config, env, model: GridModel, agent: TabularAgent, horizon: int, seed: int
) -> tuple[dict, list[float]]:
    """Greedy evaluation: ``eval_episodes`` episodes plus the exact trap analysis.

    mc and lvs act on the position state, so the exact analysis of Definition 2 applies to
    their greedy policy. ta's state carries the time, its policy graph is acyclic by
    construction; its trap flag comes from the trajectory-cycle detector on the greedy
    episodes instead.
    """
    returns, cycles = [], 0
    for k in range(cfg.tabular.eval_episodes):
        _, _, rewards, keys, truncated = run_episode(env, model, agent, True, seed + k)
        returns.append(sum(rewards))
        cycles += detect_cycle(keys, rewards, truncated) is not None
    policy = agent.greedy_policy(model.num_states)
    record = {
        "mean_return": float(np.mean(returns)),
        "cycle_episodes": cycles,
        "exact_return": policy_return(model, policy, horizon),
    }
    if agent.method == "ta":
        record.update(trap=cycles > 0, trap_states=0)
    else:
        report = find_traps(model.P, policy, model.terminal, model.start)
        record.update(trap=report.has_transient_trap, trap_states=len(report.transient_states))
    return record, returns


def run_seed(cfg: Config, method: str, gamma: float, seed: int) -> SeedResult:
    """Train one tabular agent and evaluate it periodically."""
    horizon = cfg.env.horizon or worlds.spec(cfg.env.name).horizon
    env, eval_env = make_env(cfg), make_env(cfg)
    model = env.unwrapped.model()
    agent_rng, env_seed, eval_seed = np.random.SeedSequence([seed, 2024]).generate_state(3)
    agent = TabularAgent(
        method,
        model.num_states,
        model.num_actions,
        horizon,
        cfg.tabular.lr,
        cfg.tabular.epsilon,
        gamma,
        np.random.default_rng(int(agent_rng)),
    )
    result = SeedResult(method=method, gamma=gamma, seed=seed)
    tc = cfg.tabular
    for episode in range(1, tc.episodes + 1):
        states, actions, rewards, _, _ = run_episode(
            env, model, agent, False, int(env_seed) if episode == 1 else None
        )
        agent.update(states, actions, rewards)
        result.train_returns.append(sum(rewards))
        if episode % tc.eval_every == 0 or episode == tc.episodes:
            record, returns = evaluate(
                cfg, eval_env, model, agent, horizon, int(eval_seed) + 1000 * episode
            )
            record["episode"] = episode
            result.evals.append(record)
            result.eval_returns.extend(returns)
    result.final = final_performance(result.eval_returns, tc.final_window)
    result.final_trap = bool(result.evals[-1]["trap"])
    policy = agent.greedy_policy(model.num_states)
    result.policy = policy.tolist()
    if method != "ta":
        report = find_traps(model.P, policy, model.terminal, model.start)
        result.final_trap_states = sorted(report.transient_states)
    result.train_mean = float(np.mean(result.train_returns[-tc.final_window :]))
    return result


def policy_png(env, result: SeedResult) -> np.ndarray:
    """RGB picture of a seed's final greedy policy with its transient traps ringed
    (Fig. 9(a)); one panel per item layer for Gathering; ta: its policy at t = 0."""
    grid = env.unwrapped
    policy = np.asarray(result.policy)
    policy = policy[0] if policy.ndim == 2 else policy
    layers = list(itertools.product((0, 1), repeat=len(grid.items)))[:-1] or [()]
    panels = [grid.policy_picture(policy, result.final_trap_states, flags) for flags in layers]
    cols = min(4, len(panels))
    rows = -(-len(panels) // cols)
    h, w, _ = panels[0].shape
    img = np.full((rows * (h + 4), cols * (w + 4), 3), 255, np.uint8)
    for k, panel in enumerate(panels):
        r, c = divmod(k, cols)
        img[r * (h + 4) : r * (h + 4) + h, c * (w + 4) : c * (w + 4) + w] = panel
    return img


def final_performance(eval_returns: list[float], window: int = 100) -> float:
    """Mean return of the last ``window`` greedy evaluation episodes."""
    if not eval_returns:
        return float("nan")
    return float(np.mean(eval_returns[-window:]))


def aggregate(env: str, results: list[SeedResult]) -> dict:
    """Mean and std over seeds (population std, ddof 0), CV = std / mean."""
    finals = np.array([r.final for r in results])
    mean, std = float(finals.mean()), float(finals.std())
    return {
        "env": env,
        "method": results[0].method,
        "gamma": results[0].gamma,
        "seeds": len(results),
        "final_mean": mean,
        "final_std": std,
        "cv": std / mean if mean > 0 else None,
        "train_mean": float(np.mean([r.train_mean for r in results])),
        "final_trap_seeds": int(sum(r.final_trap for r in results)),
        "trap_evals": int(sum(r.trap_evals for r in results)),
        "per_seed": [
            {
                "seed": r.seed,
                "final": r.final,
                "final_trap": r.final_trap,
                "trap_evals": r.trap_evals,
                "train_mean": r.train_mean,
            }
            for r in results
        ],
    }
