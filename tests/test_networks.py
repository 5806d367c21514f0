"""Networks: symlog, two-hot, CNN shapes, zero-initialised heads, actor distributions."""

import pytest
import torch

from dreamer_lvs.networks import (
    Actor,
    ConvDecoder,
    ConvEncoder,
    Head,
    TwoHot,
    conv_stages,
    symexp,
    symlog,
)


def test_symlog_symexp_inverse():
    x = torch.tensor([-1e4, -3.5, -1.0, 0.0, 0.5, 2.0, 1e5])
    assert torch.allclose(symexp(symlog(x)), x, rtol=1e-5)
    assert symlog(torch.tensor(0.0)) == 0.0


@pytest.mark.parametrize("value", [0.0, 1.0, -1.0, 0.3, 7.25, -123.0, 5000.0])
def test_two_hot_round_trip(value):
    twohot = TwoHot(255)
    target = twohot.target(torch.tensor([value]))  # (1, K)
    assert torch.allclose(target.sum(-1), torch.ones(1))
    assert (target > 0).sum() <= 2
    # The expectation of the bins under the two-hot weights is symlog(value) exactly.
    assert torch.allclose((target * twohot.bins).sum(-1), symlog(torch.tensor([value])), atol=1e-5)
    # Logits equal to log of the target give the value back as the mean.
    logits = torch.log(target.clamp(min=1e-12))
    assert torch.allclose(twohot.mean(logits), torch.tensor([value]), rtol=1e-3, atol=1e-4)


def test_two_hot_nll_is_minimal_at_the_target():
    twohot = TwoHot(255)
    value = torch.tensor([2.0])
    good = torch.log(twohot.target(value).clamp(min=1e-12))
    assert twohot.nll(good, value) < twohot.nll(torch.zeros(1, 255), value)


def test_zero_initialised_head_predicts_zero():
    head = Head(10, 255, 16, 1, zero_init=True)
    assert torch.allclose(TwoHot(255).mean(head(torch.randn(5, 10))), torch.zeros(5), atol=1e-5)


@pytest.mark.parametrize("size, stages, final", [(16, 2, 4), (32, 3, 4), (64, 4, 4), (96, 4, 6)])
def test_conv_encoder_decoder_shapes(size, stages, final):
    assert conv_stages(size) == stages
    enc = ConvEncoder(3, size, depth=4)
    assert enc.final == final
    x = torch.randint(0, 256, (2, 3, size, size)).float()
    emb = enc(x)
    assert emb.shape == (2, enc.out_dim) == (2, 4 * 2 ** (stages - 1) * final * final)
    dec = ConvDecoder(7, 4, size, depth=4)
    assert dec(torch.randn(2, 7)).shape == (2, 4, size, size)


@pytest.mark.parametrize("size", [4, 6, 36, 100])
def test_conv_stages_rejects_bad_sizes(size):
    with pytest.raises(ValueError):
        conv_stages(size)


def test_discrete_actor_unimix_and_one_hot():
    torch.manual_seed(0)
    actor = Actor(8, 3, discrete=True, units=16, layers=1, unimix=0.01)
    probs = actor.dist(torch.randn(4, 8)).probs
    assert torch.all(probs >= 0.01 / 3 - 1e-7)
    action = actor.sample(torch.randn(4, 8))
    assert action.shape == (4, 3) and torch.all(action.sum(-1) == 1)


def test_continuous_actor_bounded_with_gradient():
    torch.manual_seed(0)
    actor = Actor(8, 2, discrete=False, units=16, layers=1)
    feat = torch.randn(64, 8)
    action = actor.sample(feat)
    assert action.shape == (64, 2) and action.abs().max() <= 1
    action.sum().backward()  # reparameterised: gradients reach the actor
    assert actor.head.out.weight.grad is not None
    std = actor.dist(feat).base_dist.stddev
    assert torch.all(std >= 0.1 - 1e-6) and torch.all(std <= 1.0 + 1e-6)
