"""The agent against DreamerV3 and the paper: slow critics, imagined revisit detection,
oracle keys and resume."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from dreamer_lvs.config import load_config
from dreamer_lvs.envs import make_env
from dreamer_lvs.trainer import build_agent

TINY = Path(__file__).parents[1] / "configs" / "size" / "tiny.yaml"


def tiny_agent(method: str, *sets: str):
    cfg = load_config([TINY], ["env.obs=vector", f"train.method={method}", *sets])
    torch.manual_seed(0)
    env = make_env(cfg)
    return build_agent(cfg, env, torch.device("cpu")), env


@pytest.mark.parametrize("method", ["dreamer", "ta", "lvs"])
def test_slow_critics_start_as_copies_of_the_critics(method):
    agent, _ = tiny_agent(method)
    critic = agent.behavior.critic
    fast, slow = critic.net.state_dict(), critic.slow.state_dict()
    assert fast.keys() == slow.keys()
    drawn = [k for k in fast if fast[k].dim() == 2 and torch.count_nonzero(fast[k]) > 0]
    assert drawn  # the torso was drawn by init_weights, not left at zero
    for key in fast:
        assert torch.equal(fast[key], slow[key]), key


def test_imagination_compares_the_start_state_on_its_prior_logits():
    agent, env = tiny_agent("lvs", "lvs.source=imagination")
    wm, behavior = agent.wm, agent.behavior
    obs, _ = env.reset(seed=0)
    vector = torch.as_tensor(obs, dtype=torch.float32)[None, None]  # (1, 1, D)
    embed = wm.encode({"vector": vector})
    post, _ = wm.rssm.observe(
        embed, torch.zeros(1, 1, agent.actions), torch.ones(1, 1, dtype=torch.bool),
        wm.rssm.initial(1),
    )  # fmt: skip
    start = {k: v[:, 0] for k, v in post.items()}  # (1, ...) a posterior state
    prior = wm.rssm.prior_logits(start["deter"])
    assert not torch.allclose(start["logits"], prior)  # the two differ on this state
    *_, logits = behavior.imagine(wm, start, torch.ones(1))
    assert torch.equal(logits[0], prior)  # (N, S, K) the start state's prior
    assert logits.shape[0] == behavior.horizon + 1
