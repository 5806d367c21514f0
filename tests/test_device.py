"""Device and dtype handling: every method's update and acting on the CPU in fp32 and bf16,
and on CUDA where one is present (``pytest -m cuda``; skipped without a GPU)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from dreamer_lvs.config import load_config, train_presets
from dreamer_lvs.trainer import Trainer, to_tensors

CUDA = pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")

TINY = ["env.image_size=16", "train.prefill=40", "train.steps=48", "train.eval_episodes=0"]
TINY += ["record.every=0", "train.threads=1", "env.obs=pixels"]
METHODS = [
    ("dreamer", []),
    ("ta", []),
    ("lvs", []),
    ("lvs", ["lvs.source=imagination"]),
    ("lvs", ["lvs.act=actor"]),
    ("lvs", ["lvs.revisit=distance", "lvs.threshold=0.1"]),
]


def trainer_on(tmp_path, device: str, precision: str, method: str, extra: list[str]) -> Trainer:
    sets = [*TINY, f"train.device={device}", f"train.precision={precision}", *extra]
    cfg = load_config(train_presets("cliff", "tiny"), [*sets, f"train.method={method}"])
    return Trainer(cfg, tmp_path, progress=False)


def check_update_and_act(trainer: Trainer, dtype: torch.dtype) -> None:
    agent, device = trainer.agent, trainer.device
    trainer.run()  # prefill, a few updates (on the device), acting through the model
    assert trainer.counters.updates > 0 and trainer.counters.nonfinite == 0
    assert all(p.device.type == device.type for p in agent.parameters())
    batch = to_tensors(trainer.replay.sample(trainer.cfg.train.batch), device)
    assert all(v.device.type == device.type for v in batch.values())
    metrics = agent.train_step(batch)
    assert metrics["update_ok"] == 1.0 and all(math.isfinite(v) for v in metrics.values())
    assert all(p.dtype == torch.float32 for p in agent.parameters())  # autocast keeps fp32 weights
    env = trainer.eval_env
    obs, _ = env.reset(seed=0)
    action, model_action, carry = agent.act(trainer.spec.split(obs), True, agent.initial_carry())
    assert model_action.device.type == device.type and model_action.dtype == torch.float32
    assert all(v.dtype == torch.float32 for v in carry[0].values())
    assert isinstance(action, int) and 0 <= action < env.action_space.n
    with agent.autocast():
        feat = agent.wm.rssm.feature(carry[0])
        assert agent.wm.reward_head(feat).dtype == dtype


ON_CUDA = (pytest.mark.cuda, CUDA)
SETTINGS = [
    ("cpu", "fp32", torch.float32),
    ("cpu", "bf16", torch.bfloat16),
    pytest.param("cuda", "auto", torch.bfloat16, marks=ON_CUDA),
    pytest.param("cuda", "fp32", torch.float32, marks=ON_CUDA),
]


@pytest.mark.parametrize("method, extra", METHODS)
@pytest.mark.parametrize("device, precision, dtype", SETTINGS)
def test_update_and_act(tmp_path, method, extra, device, precision, dtype):
    check_update_and_act(trainer_on(tmp_path, device, precision, method, extra), dtype)


@pytest.mark.cuda
@CUDA
def test_replay_batches_are_pinned_and_copied_to_cuda():
    batch = {"image": np.zeros((2, 3, 4, 4, 3), np.uint8), "reward": np.ones((2, 3), np.float32)}
    out = to_tensors(batch, torch.device("cuda"))
    assert all(v.is_cuda for v in out.values())
    assert torch.equal(out["reward"].cpu(), torch.ones(2, 3))


def test_cuda_unavailable_is_one_clear_error(tmp_path, monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    with pytest.raises(ValueError, match="CUDA is not available"):
        trainer_on(tmp_path, "cuda", "auto", "lvs", [])


def test_taken_logits_gather_path_equals_the_per_action_path():
    from dreamer_lvs.critics import QCritic

    torch.manual_seed(0)
    critic = QCritic(feat=12, actions=4, units=16, layers=1, bins=31)
    for head in critic.net.values():
        torch.nn.init.normal_(head.out.weight)  # zero-initialised: give it values
    h = torch.randn(5, 7, 16, requires_grad=True)
    index = torch.randint(0, 4, (5, 7))
    head = critic.net["rv"]
    per_action = critic.taken_logits(head, h, index, gather=False)
    gathered = critic.taken_logits(head, h, index, gather=True)
    assert per_action.shape == (5, 7, 31)
    torch.testing.assert_close(gathered, per_action)
    (g1,) = torch.autograd.grad(per_action.square().sum(), h)
    (g2,) = torch.autograd.grad(gathered.square().sum(), h)
    torch.testing.assert_close(g1, g2)


def test_distance_revisits_in_chunks_equal_the_whole_comparison(monkeypatch):
    from dreamer_lvs import revisit
    from dreamer_lvs.networks import unimix_probs

    torch.manual_seed(1)
    logits = torch.randn(9, 3, 4, 5) * 3
    logits[4] = logits[1]  # a revisit
    probs = unimix_probs(logits, 0.01)
    tv = 0.5 * (probs[:, None] - probs[None, :]).abs().sum(-1).mean(-1)
    whole = tv <= 0.3 + 1e-6
    monkeypatch.setattr(revisit, "DISTANCE_CHUNK", 200)  # a few rows per chunk
    chunked = revisit.same_state(logits, "distance", 0.3)
    assert torch.equal(chunked, whole) and chunked[1, 4].all()


def test_compile_flag_wraps_the_cnn_and_the_rssm_steps(tmp_path, monkeypatch):
    compiled = []

    def fake_compile(fn, **kwargs):
        compiled.append((getattr(fn, "__name__", type(fn).__name__), kwargs.get("mode")))
        return fn

    monkeypatch.setattr(torch, "compile", fake_compile)
    trainer = trainer_on(tmp_path, "cpu", "fp32", "lvs", ["train.compile=true"])
    names = [name for name, _ in compiled]
    assert "img_step" in names and "posterior_logits" in names
    assert names.count("_call_impl") == 2  # the CNN encoder and decoder (Module.compile)
    assert all(mode is None for _, mode in compiled)  # CUDA graphs only on CUDA
    trainer.run()
    assert trainer.counters.updates > 0
