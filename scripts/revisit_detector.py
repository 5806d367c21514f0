"""Precision and recall of the latent revisit detectors against a world's oracle keys.

Loads a run's checkpoint, plays episodes (some with sampled actions, for variety, some
greedy), and scores every detector setting over all pairs of steps of each episode::

    python scripts/revisit_detector.py RUN_DIR [--sampled 10] [--greedy 5] [--json]

This is how the defaults of ``lvs.revisit`` and ``lvs.threshold`` were chosen (docs/method.md).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from dreamer_lvs.checkpoint import FILENAME, load_checkpoint
from dreamer_lvs.config import load_config
from dreamer_lvs.envs import make_env
from dreamer_lvs.evaluation import latent_pairs, oracle_pairs, run_episodes
from dreamer_lvs.revisit import PairCounts
from dreamer_lvs.trainer import build_agent, setup_torch

SETTINGS = (
    [("code", t / 16) for t in (0, 1, 2, 3, 4, 6)]
    + [("distance", t) for t in (0.02, 0.05, 0.1, 0.2, 0.3, 0.4)]
    + [("embed", t) for t in (0.001, 0.003, 0.01, 0.02, 0.05, 0.1)]
)


def load_agent(run_dir: Path):
    """``(cfg, env, agent)`` of a run folder: its config and its checkpoint's weights."""
    cfg = load_config([run_dir / "config.yaml"], [])
    data = load_checkpoint(run_dir / FILENAME)
    env = make_env(cfg)
    agent = build_agent(cfg, env, setup_torch(cfg))
    agent.load_state_dict(data["agent"])
    agent.eval()
    return cfg, env, agent


def score(run_dir: Path, sampled: int, greedy: int, seed: int = 123) -> list[dict]:
    cfg, env, agent = load_agent(run_dir)
    torch.manual_seed(seed)
    act = agent.act
    agent.act = lambda obs, first, carry, greedy=False: act(obs, first, carry, greedy=False)
    episodes = run_episodes(agent, env, sampled, seed, embed=True)
    agent.act = act
    episodes += run_episodes(agent, env, greedy, seed + sampled, embed=True)
    rows = []
    for mode, threshold in SETTINGS:
        counts = PairCounts()
        for e in episodes:
            latents = e["embed"] if mode == "embed" else e["logits"]
            predicted = latent_pairs(latents, mode, threshold, cfg.model.unimix)
            counts.add(predicted, oracle_pairs(e["keys"][:-1]))
        rows.append(
            {
                "mode": mode,
                "threshold": threshold,
                "precision": counts.precision,
                "recall": counts.recall,
                "true_pairs": counts.actual,
                "predicted_pairs": counts.predicted,
            }
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--sampled", type=int, default=10, help="episodes with sampled actions")
    parser.add_argument("--greedy", type=int, default=5, help="greedy episodes")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rows = score(args.run_dir, args.sampled, args.greedy)
    if args.json:
        print(json.dumps(rows))
        return
    for r in rows:
        p = "n/a" if r["precision"] is None else f"{r['precision']:.3f}"
        q = "n/a" if r["recall"] is None else f"{r['recall']:.3f}"
        print(
            f"{r['mode']:8s} threshold {r['threshold']:.4f}  precision {p}  recall {q}"
            f"  ({r['true_pairs']} true pairs, {r['predicted_pairs']} predicted)"
        )


if __name__ == "__main__":
    main()
