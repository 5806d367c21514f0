"""Why ``ta``'s latent revisit recall is low: the time channel, checked on a run's checkpoint.

``python scripts/ta_time_channel.py RUN_DIR [EPISODES]`` runs greedy episodes of a ``ta``
run (its ``config.yaml`` and ``checkpoint.pt``) and scores the latent detector against the
world's oracle key (the cell, without the time), binned by the step gap of each true revisit
pair: once with the real posterior, once with the posterior of the same step's image with the
time channel set to 0 at the same recurrent state. Recall that rises with the channel zeroed
says the time in the image splits the code; what stays low at long gaps is the time the
recurrent state carries. Prints a line per gap bin.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch
from revisit_detector import load_agent  # scripts/ is the script's own folder

from dreamer_lvs.evaluation import detector_setting, latent_pairs, oracle_pairs
from dreamer_lvs.world_model import ObsSpec

BINS = ((1, 2), (3, 5), (6, 10), (11, 30), (31, 10_000))


def episodes(agent, env, n: int) -> list[dict]:
    """Greedy episodes with the real and the time-zeroed posterior logits of each step."""
    spec = ObsSpec.from_space(env.observation_space)
    out = []
    for i in range(n):
        obs, info = env.reset(seed=i)
        carry = agent.initial_carry()
        first, keys, real, zeroed = True, [info.get("revisit_key")], [], []
        while True:
            blank = obs.copy()
            blank[..., -1] = 0  # the time channel
            _, _, other = agent.act(spec.split(blank), first, carry, greedy=True)
            action, _, carry = agent.act(spec.split(obs), first, carry, greedy=True)
            real.append(carry[0]["logits"][0].float().cpu())
            zeroed.append(other[0]["logits"][0].float().cpu())
            obs, _, terminated, truncated, info = env.step(action)
            first = False
            keys.append(info.get("revisit_key"))
            if terminated or truncated:
                break
        out.append({"keys": keys[:-1], "real": torch.stack(real), "zeroed": torch.stack(zeroed)})
    return out


def main(argv: list[str]) -> None:
    run = Path(argv[0])
    cfg, env, agent = load_agent(run)
    if cfg.train.method != "ta":
        raise SystemExit(f"{run}: a ta run is needed, this one is {cfg.train.method}")
    mode, threshold, unimix = detector_setting(cfg)
    if mode == "embed":  # this check reads the posterior's logits: the exact code match
        mode, threshold = "code", 0.0
    counts = np.zeros((3, len(BINS)))  # true pairs, real hits, zeroed hits
    for e in episodes(agent, env, int(argv[1]) if len(argv) > 1 else 10):
        actual = oracle_pairs(e["keys"])  # (T, T)
        real, zeroed = (latent_pairs(e[k], mode, threshold, unimix) for k in ("real", "zeroed"))
        i, j = np.triu_indices(len(e["keys"]), 1)
        for b, (lo, hi) in enumerate(BINS):
            pairs = actual[i, j] & (j - i >= lo) & (j - i <= hi)
            counts[:, b] += [pairs.sum(), (real[i, j] & pairs).sum(), (zeroed[i, j] & pairs).sum()]
    labels = [f"gap {lo}-{hi}" for lo, hi in BINS] + ["all gaps"]
    for label, (n, real, zeroed) in zip(labels, np.c_[counts, counts.sum(axis=1)].T, strict=True):
        print(
            f"{label}: {int(n)} true revisit pairs, recall {real / max(n, 1):.3f},"
            f" time channel 0: {zeroed / max(n, 1):.3f}"
        )


if __name__ == "__main__":
    main(sys.argv[1:])
