"""How often the random prefill policy reaches a world's reward, per mean hold.

Plays episodes of :class:`dreamer_lvs.prefill.HeldRandomActions` (the prefill's policy:
uniform actions, each held for a geometric number of steps of mean ``hold``) on a world's
vector observations, which the policy never reads, and prints, per hold, the share of
episodes with a positive return, the mean return and the mean length::

    python scripts/prefill_reach.py --env doom [--holds 1 4 8 16] [--episodes 100] [--json]

This is how ``train.prefill_hold`` of the ViZDoom preset was chosen (docs/method.md).
Episode seeds come from ``numpy.random.default_rng(seed)``, the same for every hold.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import worlds
from dreamer_lvs.prefill import HeldRandomActions


def reach(env_name: str, hold: float, episodes: int, seed: int) -> dict[str, float]:
    """Share of episodes with a positive return, mean return and length, for one hold."""
    env = worlds.make(env_name, obs="vector")
    seeds = np.random.default_rng(seed).integers(2**31, size=episodes)
    policy = HeldRandomActions(env.action_space, np.random.default_rng(seed + 1), hold)
    returns, lengths = [], []
    start = time.perf_counter()
    for episode_seed in seeds:
        env.reset(seed=int(episode_seed))
        policy.reset()
        total, length, done = 0.0, 0, False
        while not done:
            _, reward, terminated, truncated, _ = env.step(policy())
            total, length, done = total + float(reward), length + 1, terminated or truncated
        returns.append(total)
        lengths.append(length)
    env.close()
    return {
        "hold": hold,
        "episodes": episodes,
        "reached": float(np.mean(np.array(returns) > 0)),
        "mean_return": float(np.mean(returns)),
        "mean_length": float(np.mean(lengths)),
        "wall_s": time.perf_counter() - start,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="doom", help="world short name (doom)")
    parser.add_argument("--holds", type=float, nargs="+", default=[1, 4, 8, 16])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = parser.parse_args()
    if args.episodes < 1 or min(args.holds) < 1:
        parser.error("--episodes must be >= 1 and every hold >= 1")
    rows = [reach(args.env, hold, args.episodes, args.seed) for hold in args.holds]
    if args.json:
        print(json.dumps({"env": args.env, "seed": args.seed, "rows": rows}, indent=1))
        return
    print(f"{args.env}: {args.episodes} episodes per hold, seed {args.seed}")
    print("hold  reached  mean return  mean length  wall s")
    for r in rows:
        print(
            f"{r['hold']:>4g}  {r['reached']:7.2f}  {r['mean_return']:11.3f}  "
            f"{r['mean_length']:11.1f}  {r['wall_s']:6.1f}"
        )


if __name__ == "__main__":
    main()
