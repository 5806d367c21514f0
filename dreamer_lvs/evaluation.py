"""Greedy evaluation of a Dreamer-family agent: returns, traps, cycles, values at the
start state, and the latent revisit detector scored against the world's oracle keys.

- Grid worlds (an exact model): the agent's greedy action in every state, read at the end
  of the path its own greedy policy takes there from the start (``greedy_grid_policy``),
  goes through the exact trap analysis of Definition 2 (``traps.find_traps``):
  ``trap_states`` is the number of states inside transient traps of that policy.
  That policy reads one action per state, where the recurrent agent may act otherwise
  on a later visit: ``trap_states_held`` counts the trap states from which the agent,
  arriving with its own history, can end the episode in a closed cycle
  (``traps.held_states``); the others are detours it leaves.
  ``ta``'s policy depends on the time, so its policy graph over positions is not
  defined; as for the tabular agents its trap flag comes from the cycle detector and
  ``trap_states`` is None.
- Every world: ``cycle_rate``, the fraction of greedy episodes that end in a closed
  cycle (``traps.detect_cycle`` on the ``revisit_key`` sequence).
- ``revisit_precision`` / ``revisit_recall``: over all pairs of steps of the evaluation
  episodes, the latent detector (``lvs.revisit`` and ``lvs.threshold``; ``code`` when
  LVS detection is off) against equality of the oracle keys.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from dreamer_lvs.revisit import LATENT_MODES, PairCounts, key_id, same_state
from dreamer_lvs.traps import (
    detect_cycle,
    find_traps,
    held_states,
    paths_to,
    policy_paths,
    shortest_paths,
)
from dreamer_lvs.world_model import ObsSpec


def run_episodes(agent, env, episodes: int, seed: int, embed: bool = False) -> list[dict[str, Any]]:
    """Greedy episodes (argmax actions, latent modes) with their per-step records; with
    ``embed`` also the encoder's embeddings of the observations."""
    spec = ObsSpec.from_space(env.observation_space)
    out = []
    for i in range(episodes):
        obs, info = env.reset(seed=seed + i)
        carry = agent.initial_carry()
        first, rewards, keys, logits = True, [], [info.get("revisit_key")], []
        seen, start_values = [], None
        while True:
            part = spec.split(obs)
            if embed:
                seen.append(part)
            action, _, carry = agent.act(part, first, carry, greedy=True)
            if first:
                with torch.no_grad():
                    feat = agent.wm.rssm.feature(carry[0])
                    values = agent.behavior.values(feat)
                start_values = {k: v[0].float().cpu().numpy().tolist() for k, v in values.items()}
            logits.append(carry[0]["logits"][0].float().cpu())
            obs, reward, terminated, truncated, info = env.step(action)
            first = False
            rewards.append(float(reward))
            keys.append(info.get("revisit_key"))
            if terminated or truncated:
                break
        out.append(
            {
                "return": float(sum(rewards)),
                "length": len(rewards),
                "terminated": bool(terminated),
                "truncated": bool(truncated and not terminated),
                "rewards": rewards,
                "keys": keys,  # s_0 .. s_T
                "logits": torch.stack(logits),  # (T, S, K): states s_0 .. s_{T-1}
                "start_values": start_values,
            }
        )
        if embed:  # (T, E): states s_0 .. s_{T-1}
            out[-1]["embed"] = agent.encode_batch(
                {k: np.stack([o[k] for o in seen]) for k in seen[0]}
            )
    return out


def greedy_grid_policy(agent, env) -> np.ndarray | None:
    """``(S,)`` the agent's greedy action in every state of a grid world's exact model;
    None for worlds without an exact model.

    The agent's model state carries the episode's history, so "its action in a state"
    needs a history that leads there, fed through the model as in a real episode:
    - the states the greedy policy reaches from the start are read at the end of the first
      path the policy itself takes to them, slips included (``traps.policy_paths``), so a
      state on the agent's route is read with the history the agent brings to it;
    - every other state (off the policy's graph, so outside the trap analysis, but drawn
      on the recordings' policy map) along a shortest path of intended moves from the start
      (``traps.shortest_paths``); a state no path reaches gets its first-step action (a
      fresh model state, which only the start ever has in an episode).
    """
    found = _grid_policy(agent, env)
    return None if found is None else found.policy


@dataclass
class _GridPolicy:
    policy: np.ndarray  # (S,) greedy action per state
    tree: tuple  # (parent, action, depth) of the first paths (traps.policy_paths)
    embed: torch.Tensor  # (S, E) the states' observations embedded


def _grid_policy(agent, env) -> _GridPolicy | None:
    base = env.unwrapped
    if not hasattr(base, "model") or not hasattr(base, "observe"):
        return None
    model = base.model()
    spec = ObsSpec.from_space(env.observation_space)
    obs = [spec.split(base.observe(s)) for s in model.states]
    batch = {k: np.stack([o[k] for o in obs]) for k in obs[0]}
    embed = agent.encode_batch(batch)

    def greedy(paths, acts, ends):
        return agent.greedy_states_along(embed, paths, acts, ends)[1]

    *tree, policy = policy_paths(model.P, model.start, model.terminal, greedy)
    rest = np.flatnonzero(policy < 0)
    if len(rest):
        short = shortest_paths(model.P, model.start, model.terminal)
        policy[rest] = greedy(*paths_to(*short, rest))
    return _GridPolicy(policy, tuple(tree), embed)


def held_trap_states(agent, env, found: _GridPolicy, trap: frozenset[int]) -> int:
    """How many states of ``trap`` the agent, arriving with its own history, can end the
    episode in a closed cycle from (``traps.held_states``): the traps that are not
    detours of a policy with memory."""
    model = env.unwrapped.model()
    horizon = env.spec.max_episode_steps if env.spec is not None else None
    if horizon is None:
        raise ValueError("the trap check needs the world's time limit (max_episode_steps)")

    def begin(states):
        return agent.greedy_states_along(found.embed, *paths_to(*found.tree, states))

    def step(carry, rows, actions, states):
        rows = torch.as_tensor(rows, device=agent.device)
        carry = {k: v[rows] for k, v in carry.items()}
        index = torch.as_tensor(states, device=found.embed.device)
        return agent.greedy_step(carry, actions, found.embed[index])

    depth = found.tree[2]
    held = held_states(model.P, model.terminal, trap, depth, horizon, begin, step, model.R)
    return len(held)


def evaluate(agent, env, episodes: int, seed: int, cfg=None) -> dict[str, Any]:
    """Greedy episodes and the trap, cycle and revisit figures of one evaluation.

    Returns:
        ``{"episodes": [...], "trap_states", "trap", "trap_states_held", "cycle_rate",
        "start_values",
        "revisit_precision", "revisit_recall", "revisit_pairs"}``.
    """
    eps = run_episodes(agent, env, episodes, seed, embed=detector_setting(cfg)[0] == "embed")
    cycles = [
        detect_cycle(e["keys"], e["rewards"], e["truncated"]) is not None
        for e in eps
        if None not in e["keys"]
    ]
    cycle_rate = float(np.mean(cycles)) if cycles else None
    method = cfg.train.method if cfg is not None else "dreamer"
    trap_states, trap, held = None, None, None
    if method != "ta":
        found = _grid_policy(agent, env)
        if found is not None:
            model = env.unwrapped.model()
            report = find_traps(model.P, found.policy, model.terminal, model.start)
            trap_states, trap = len(report.transient_states), report.has_transient_trap
            held = held_trap_states(agent, env, found, report.transient_states)
    if trap is None and cycle_rate is not None:
        trap = cycle_rate > 0
    counts = revisit_counts(eps, cfg)
    return {
        "episodes": [
            {k: e[k] for k in ("return", "length", "terminated", "truncated")} for e in eps
        ],
        "trap_states": trap_states,
        "trap": trap,
        "trap_states_held": held,
        "cycle_rate": cycle_rate,
        "start_values": eps[0]["start_values"] if eps else None,
        "revisit_precision": None if counts is None else counts.precision,
        "revisit_recall": None if counts is None else counts.recall,
        "revisit_pairs": None if counts is None else counts.actual,
    }


def revisit_counts(eps: list[dict[str, Any]], cfg=None) -> PairCounts | None:
    """The latent detector against the oracle keys over the episodes' steps."""
    mode, threshold, unimix = detector_setting(cfg)
    counts = PairCounts()
    for e in eps:
        keys = e["keys"][:-1]  # s_0 .. s_{T-1}, the states of the logits
        if None in keys:
            return None
        latents = e["embed"] if mode == "embed" else e["logits"]
        counts.add(latent_pairs(latents, mode, threshold, unimix), oracle_pairs(keys))
    return counts


def detector_setting(cfg=None) -> tuple[str, float, float]:
    """``(mode, threshold, unimix)`` of the latent detector an evaluation scores: the run's
    ``lvs.revisit`` and ``lvs.threshold`` when latent, else exact code match."""
    mode, threshold, unimix = "code", 0.0, 0.01
    if cfg is not None:
        if cfg.lvs.revisit in LATENT_MODES:
            mode, threshold = cfg.lvs.revisit, cfg.lvs.threshold
        unimix = cfg.model.unimix
    return mode, threshold, unimix


def oracle_pairs(keys: list) -> np.ndarray:
    """``(T, T)`` bool: ``[t, i]`` True when steps t and i have equal oracle keys."""
    ids = torch.tensor([key_id(k) for k in keys])[:, None]  # (T, 1)
    return same_state(None, "oracle", keys=ids)[..., 0].numpy()


def latent_pairs(latents: torch.Tensor, mode: str, threshold: float, unimix: float) -> np.ndarray:
    """``(T, T)`` bool: the latent detector's "same state" on one episode's latents: its
    ``(T, S, K)`` logits, or its ``(T, E)`` embeddings for ``embed``."""
    if mode == "embed":
        return same_state(None, mode, threshold, embed=latents[:, None])[..., 0].numpy()
    return same_state(latents[:, None], mode, threshold, unimix=unimix)[..., 0].numpy()
