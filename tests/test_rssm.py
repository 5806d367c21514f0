"""RSSM: observe / imagine shapes, resets at episode starts, KL balancing and free bits."""

import math

import torch

from dreamer_lvs.rssm import RSSM, categorical_kl


def make(seed=0):
    torch.manual_seed(seed)
    return RSSM(embed=6, action=3, deter=8, hidden=8, stoch=4, classes=5)


def test_observe_and_imagine_shapes():
    rssm = make()
    B, T, H = 2, 7, 4
    post, prior = rssm.observe(
        torch.randn(B, T, 6),
        torch.zeros(B, T, 3),
        torch.zeros(B, T, dtype=torch.bool),
        rssm.initial(B),
    )
    for states in (post, prior):
        assert states["deter"].shape == (B, T, 8)
        assert states["stoch"].shape == (B, T, 4, 5)
        assert states["logits"].shape == (B, T, 4, 5)
    assert rssm.feature(post).shape == (B, T, 8 + 20)
    # The stochastic state is one-hot in the forward pass.
    assert torch.allclose(post["stoch"].sum(-1), torch.ones(B, T, 4))
    start = {k: v.flatten(0, 1) for k, v in post.items()}
    policy = lambda feat: torch.nn.functional.one_hot(  # noqa: E731
        torch.zeros(len(feat), dtype=torch.long), 3
    ).float()
    states, actions = rssm.imagine(policy, start, H)
    assert states["deter"].shape == (H + 1, B * T, 8)
    assert actions.shape == (H, B * T, 3)
    assert torch.equal(states["deter"][0], start["deter"])


def test_is_first_resets_to_the_initial_state():
    rssm = make()
    embed = torch.randn(1, 1, 6)
    action = torch.ones(1, 1, 3)
    first = torch.ones(1, 1, dtype=torch.bool)
    garbage = {k: v + 5.0 for k, v in rssm.initial(1).items()}
    post_a, _ = rssm.observe(embed, action, first, garbage)
    # Same as starting from the initial state with a zero action.
    post_b, _ = rssm.observe(embed, torch.zeros(1, 1, 3), first, rssm.initial(1))
    assert torch.allclose(post_a["deter"], post_b["deter"])
    assert torch.allclose(post_a["logits"], post_b["logits"])


def test_straight_through_gradient_reaches_the_logits():
    rssm = make()
    post, _ = rssm.observe(
        torch.randn(2, 3, 6),
        torch.zeros(2, 3, 3),
        torch.zeros(2, 3, dtype=torch.bool),
        rssm.initial(2),
    )
    rssm.feature(post).sum().backward()
    assert rssm.obs_embed.weight.grad is not None
    assert rssm.obs_embed.weight.grad.abs().sum() > 0


def test_categorical_kl_zero_for_equal_and_matches_hand_value():
    logits = torch.randn(3, 4, 5)
    assert torch.allclose(categorical_kl(logits, logits, 0.0), torch.zeros(3), atol=1e-6)
    p = torch.tensor([[[math.log(0.5), math.log(0.5)]]])  # one group, two classes
    q = torch.tensor([[[math.log(0.9), math.log(0.1)]]])
    expected = 0.5 * math.log(0.5 / 0.9) + 0.5 * math.log(0.5 / 0.1)
    assert torch.allclose(categorical_kl(p, q, 0.0), torch.tensor([expected]), atol=1e-6)


def test_kl_balancing_free_bits_and_gradients():
    rssm = make()
    post_logits = torch.randn(2, 3, 4, 5, requires_grad=True)
    prior_logits = torch.randn(2, 3, 4, 5, requires_grad=True)
    post, prior = {"logits": post_logits}, {"logits": prior_logits}
    dyn, rep, kl = rssm.kl_loss(post, prior, free=1.0)
    raw = categorical_kl(post_logits, prior_logits, rssm.unimix)
    assert torch.allclose(dyn, raw.clamp(min=1.0)) and torch.allclose(rep, raw.clamp(min=1.0))
    assert torch.allclose(kl, raw)
    # dyn trains only the prior, rep only the posterior.
    (g_post,) = torch.autograd.grad(dyn.sum(), post_logits, allow_unused=True, retain_graph=True)
    assert g_post is None
    (g_prior,) = torch.autograd.grad(rep.sum(), prior_logits, allow_unused=True)
    assert g_prior is None
    # Below the free bits the loss is constant: no gradient at all.
    same = torch.randn(1, 1, 4, 5, requires_grad=True)
    dyn, _, _ = rssm.kl_loss({"logits": same}, {"logits": same.detach().clone()}, free=1.0)
    assert dyn.item() == 1.0


def test_observe_matches_the_step_by_step_recurrence():
    # Each step of observe is what obs_step computes from the previous posterior (with
    # resets at episode starts), so a faster observe can be checked against obs_step.
    rssm = make(3)
    B, T = 3, 6
    embed = torch.randn(B, T, 6)
    action = torch.nn.functional.one_hot(torch.randint(0, 3, (B, T)), 3).float()
    first = torch.zeros(B, T, dtype=torch.bool)
    first[:, 0] = True
    first[1, 3] = True
    post, prior = rssm.observe(embed, action, first, rssm.initial(B))
    state = rssm.initial(B)
    for t in range(T):
        step_post, step_prior = rssm.obs_step(state, action[:, t], embed[:, t], first[:, t])
        assert torch.allclose(step_prior["deter"], post["deter"][:, t], atol=1e-6)
        assert torch.allclose(step_prior["logits"], prior["logits"][:, t], atol=1e-5)
        assert torch.allclose(step_post["logits"], post["logits"][:, t], atol=1e-5)
        # Continue from observe's own sample, so that both paths see the same latents.
        state = {k: v[:, t] for k, v in post.items()}
    assert torch.allclose(prior["stoch"].sum(-1), torch.ones(B, T, 4))
