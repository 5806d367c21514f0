"""The agent against DreamerV3 and the paper: slow critics, imagined revisit detection,
oracle keys and resume."""

from __future__ import annotations

from pathlib import Path

import numpy as np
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


def test_world_model_rejects_images_that_are_not_square():
    from dreamer_lvs.world_model import ObsSpec, WorldModel

    cfg = load_config([TINY]).model
    with pytest.raises(ValueError, match="square, got 16 x 24"):
        WorldModel(ObsSpec({"image": (16, 24, 3)}, {}), 4, cfg)
    WorldModel(ObsSpec({"image": (16, 16, 3)}, {}), 4, cfg)  # square is fine


def test_ta_time_channel_tells_every_step_of_a_horizon_over_255_apart():
    from dreamer_lvs.envs import time_channel

    horizon = 300  # Doom's
    channels = [time_channel(64, 64, t / horizon) for t in range(horizon + 1)]
    assert all(c.shape == (64, 64, 1) and c.dtype == np.uint8 for c in channels)
    assert len({c.tobytes() for c in channels}) == horizon + 1  # no two steps alike
    means = np.array([c.mean() for c in channels])
    np.testing.assert_allclose(means, 255 * np.arange(horizon + 1) / horizon, atol=1 / 4096)
    assert (np.diff(means) > 0).all()
    # a constant channel has 256 levels: 45 of these 301 steps would share one
    assert len({round(255 * t / horizon) for t in range(horizon + 1)}) == 256


def test_a_killed_and_resumed_run_logs_and_counts_as_an_uninterrupted_one(tmp_path, monkeypatch):
    import shutil

    from dreamer_lvs.checkpoint import load_checkpoint
    from dreamer_lvs.logger import read_jsonl
    from dreamer_lvs.trainer import Trainer

    sets = ["env.obs=vector", "train.method=lvs", "train.steps=400", "train.prefill=100"]
    sets += ["train.eval_every=50", "train.eval_episodes=2", "train.checkpoint_every=40"]
    sets += ["train.log_every=50", "record.every=0", "train.threads=1", "train.chunk=64"]
    cfg = load_config([TINY], sets)
    killed = tmp_path / "killed"
    evaluate = Trainer._evaluate

    def evaluate_and_snapshot(self, start, final=False):
        evaluate(self, start, final)
        if self.counters.evals == 6:  # a kill here: flushed logs past the last checkpoint
            shutil.copytree(self.dir, killed)

    monkeypatch.setattr(Trainer, "_evaluate", evaluate_and_snapshot)
    whole = Trainer(cfg, tmp_path / "whole", progress=False)
    whole.run()
    monkeypatch.setattr(Trainer, "_evaluate", evaluate)
    saved = load_checkpoint(killed / "checkpoint.pt")["counters"]
    assert 0 < saved["env_steps"] < 300 and saved["episode_steps"] == 0  # at an episode end
    assert read_jsonl(killed / "evals.jsonl")[-1]["env_step"] > saved["env_steps"]
    resumed = Trainer(cfg, killed, resume=True, progress=False)
    resumed.run()

    timing = ("eval_s", "wall_s", "env_steps_per_s", "updates_per_s")
    for name in ("episodes", "evals", "metrics"):
        rows = [read_jsonl(d / f"{name}.jsonl") for d in (tmp_path / "whole", killed)]
        rows = [[{k: v for k, v in r.items() if k not in timing} for r in x] for x in rows]
        assert rows[0] == rows[1], name
    a, b = (dataclasses_asdict(t.counters) for t in (whole, resumed))
    assert a == b
    wa, wb = whole.agent.state_dict(), resumed.agent.state_dict()
    assert all(torch.equal(wa[k], wb[k]) for k in wa)


def test_the_final_evaluation_holds_the_last_greedy_episodes_and_resumes_alike(tmp_path):
    from dreamer_lvs.compare import Job, is_finished
    from dreamer_lvs.logger import read_jsonl
    from dreamer_lvs.trainer import Trainer

    sets = ["env.obs=vector", "train.method=lvs", "train.steps=200", "train.prefill=100"]
    sets += ["train.eval_every=100", "record.every=0", "train.threads=1"]
    cfg = load_config([TINY], [*sets, "train.final_episodes=5", "train.final_window=5"])
    whole = Trainer(cfg, tmp_path / "whole", progress=False).run()
    evals = read_jsonl(tmp_path / "whole" / "evals.jsonl")
    assert [(e["env_step"], e["final"], len(e["returns"])) for e in evals] == [
        (100, False, 2),
        (200, False, 2),
        (200, True, 5),
    ]  # the periodic evaluations keep their schedule; the final one comes last
    assert whole["final_evaluated"] and whole["final_window_episodes"] == 5
    assert whole["final_return"] == pytest.approx(np.mean(evals[-1]["returns"]))

    # A run that reached its steps without it gets it on resume, and only it: the same
    # episodes as the run above, no more training.
    early = tmp_path / "early"
    old = load_config([TINY], [*sets, "train.final_episodes=0", "train.final_window=5"])
    before = Trainer(old, early, progress=False).run()
    assert not before["final_evaluated"]
    job = Job("cliff", "dreamer", "lvs", 1.0, cfg.seed, cfg, early)
    assert not is_finished(job)
    after = Trainer(cfg, early, resume=True, progress=False).run()
    assert is_finished(job)
    assert (after["env_steps"], after["updates"]) == (before["env_steps"], before["updates"])
    timing = ("eval_s", "wall_s")
    rows = [read_jsonl(d / "evals.jsonl") for d in (tmp_path / "whole", early)]
    rows = [[{k: v for k, v in r.items() if k not in timing} for r in x] for x in rows]
    assert rows[0] == rows[1]
    assert after["final_return"] == whole["final_return"]


def dataclasses_asdict(counters) -> dict:
    import dataclasses

    out = dataclasses.asdict(counters)
    out.pop("wall_s")
    return out


@pytest.mark.parametrize("recall, warned", [(0.2, True), (0.8, False), (None, False)])
def test_evaluations_warn_when_the_detector_misses_most_revisits(
    tmp_path, monkeypatch, capsys, recall, warned
):
    import dreamer_lvs.trainer as trainer

    real = trainer.evaluate

    def evaluate(*args, **kwargs):
        return {**real(*args, **kwargs), "revisit_recall": recall}

    monkeypatch.setattr(trainer, "evaluate", evaluate)
    sets = ["env.obs=vector", "train.method=lvs", "train.steps=60", "train.prefill=40"]
    sets += ["train.eval_every=30", "train.eval_episodes=1", "record.every=0"]
    trainer.Trainer(load_config([TINY], sets), tmp_path, progress=False).run()
    err = capsys.readouterr().err
    assert ("revisit recall 0.20 < 0.5 at env step 30" in err) is warned
    assert ("warning" in err) is warned


def test_prior_heads_train_reward_and_continue_on_the_prior_features():
    from dreamer_lvs.trainer import to_tensors

    def losses(weight: float, drawn_head: bool = False):
        agent, env = tiny_agent("lvs", f"model.prior_heads={weight}")
        if drawn_head:  # past the zero-initialised output layer, gradients reach the prior
            with torch.no_grad():
                [p for p in agent.wm.reward_head.parameters() if p.dim() == 2][-1].normal_()
        obs, _ = env.reset(seed=0)
        T = 6
        batch = {
            "vector": np.repeat(np.asarray(obs, np.float32)[None, None], T, 1),
            "action": np.zeros((1, T, agent.actions), np.float32),
            "reward": np.array([[0, 0, 0, 0, 0, 1]], np.float32),
            "is_first": np.array([[1, 0, 0, 0, 0, 0]], bool),
            "is_terminal": np.array([[0, 0, 0, 0, 0, 1]], bool),
        }
        out, *_ = agent.wm.loss(to_tensors(batch, torch.device("cpu")))
        return agent, out

    _, plain = losses(0.0)
    assert "reward_prior" not in plain and "cont_prior" not in plain
    agent, both = losses(1.0)
    assert both["reward_prior"] > 0 and both["cont_prior"] > 0
    assert agent.loss_scales["reward_prior"] == agent.loss_scales["cont_prior"] == 1.0
    agent, both = losses(1.0, drawn_head=True)
    (grad,) = torch.autograd.grad(both["reward_prior"], agent.wm.rssm.img_out[-1].weight)
    assert grad.abs().sum() > 0  # the prior learns to predict the reward


def test_prefill_actions_are_held_for_a_geometric_number_of_steps():
    import gymnasium as gym

    from dreamer_lvs.prefill import HeldRandomActions
    from dreamer_lvs.seeding import PREFILL, stream_rng

    def actions(hold: float, n: int, reset_every: int = 0) -> list[int]:
        policy = HeldRandomActions(gym.spaces.Discrete(4), stream_rng(0, PREFILL), hold)
        out = []
        for k in range(n):
            if reset_every and k % reset_every == 0:
                policy.reset()
            out.append(policy())
        return out

    # hold 1 is DreamerV3's uniform prefill, draw for draw.
    assert actions(1, 300) == stream_rng(0, PREFILL).integers(4, size=300).tolist()
    # hold 8: runs of one action, of mean length 8 (two runs of the same action in a row
    # merge, so the mean of what is seen is 8 / (1 - 1/4) for 4 actions).
    held = np.array(actions(8, 40000))
    changes = np.count_nonzero(np.diff(held)) + 1
    assert len(held) / changes == pytest.approx(8 / 0.75, rel=0.05)
    assert np.bincount(held, minlength=4) / len(held) == pytest.approx([0.25] * 4, abs=0.04)
    # A reset (every episode start) ends the hold.
    held = np.array(actions(1000, 200, reset_every=10)).reshape(20, 10)
    assert all(len(set(row)) == 1 for row in held)  # mean hold 1000: each episode one action
    assert len({row[0] for row in held}) > 1  # but each episode its own
    box = HeldRandomActions(gym.spaces.Box(-1.0, 1.0, (2,)), stream_rng(0, PREFILL), 4)
    drawn = np.array([box() for _ in range(400)])
    assert drawn.dtype == np.float32 and np.abs(drawn).max() <= 1.0
    assert 50 < len(np.unique(drawn[:, 0])) < 200  # about 400 / 4 distinct actions
    with pytest.raises(ValueError, match="hold must be >= 1"):
        HeldRandomActions(gym.spaces.Discrete(4), stream_rng(0, PREFILL), 0.5)


def test_the_trainer_prefills_with_held_actions_restarted_each_episode(tmp_path):
    from dreamer_lvs.trainer import Trainer

    sets = ["env.obs=vector", "train.prefill_hold=1000", "train.prefill=300", "train.steps=300"]
    sets += ["record.every=0", "train.threads=1", "train.eval_episodes=0"]
    trainer = Trainer(load_config([TINY], sets), tmp_path / "run", progress=False)
    taken: list[list[int]] = [[]]
    step, reset = trainer.env.step, trainer.env.reset

    def record_step(action):
        taken[-1].append(int(action))
        return step(action)

    def record_reset(**kwargs):
        taken.append([])
        return reset(**kwargs)

    trainer.env.step, trainer.env.reset = record_step, record_reset
    trainer.run()
    episodes = [a for a in taken if a]
    assert sum(map(len, episodes)) == 300 and len(episodes) > 2
    assert all(len(set(a)) == 1 for a in episodes)  # a mean hold of 1,000: one action each
