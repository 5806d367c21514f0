"""Behaviour learning in imagination: DreamerV3's actor-critic.

From every replayed posterior state the actor imagines ``horizon`` steps in the world
model; the critic learns lambda-returns of those trajectories and the actor follows
normalised advantages (REINFORCE for discrete actions, dynamics backpropagation for
continuous ones). The target computation sits in :meth:`ImagBehavior.targets` so that
other critics (LVS, #4) can replace it.

Shape legend: H horizon, N start states (B*T), F feature, A action size.
"""

from __future__ import annotations

import contextlib

import torch
from torch import nn

from dreamer_lvs.critics import Critic, ReturnNorm
from dreamer_lvs.networks import Actor
from dreamer_lvs.returns import lambda_return
from dreamer_lvs.rssm import State


class ImagBehavior(nn.Module):
    """Vanilla Dreamer behaviour.

    Args:
        feat: RSSM feature size F.
        actions: number of discrete actions, or continuous action dimension.
        discrete: action kind.
        model_cfg: a ``ModelConfig`` (sizes).
        cfg: a ``BehaviorConfig`` (horizon, discount, lambda, entropy, slow critic).
    """

    def __init__(self, feat: int, actions: int, discrete: bool, model_cfg, cfg):
        super().__init__()
        self.cfg, self.discrete = cfg, discrete
        units, layers = model_cfg.units, model_cfg.mlp_layers
        self.actor = Actor(feat, actions, discrete, units, layers, model_cfg.unimix)
        self.critic = Critic(feat, units, layers, model_cfg.bins)
        self.retnorm = ReturnNorm(cfg.retnorm_decay)

    def imagine(self, wm, start: State, start_cont: torch.Tensor):
        """Imagined trajectories from ``start`` (batch N).

        Returns:
            feat ``(H + 1, N, F)``, action ``(H, N, A)``, reward ``(H, N)`` (on arriving in
            states 1..H), cont ``(H, N)``, weight ``(H, N)``: the discounted probability that
            states 0..H-1 are reached (``start_cont`` times the product of the predicted
            continue flags and gamma).
        """
        grad = contextlib.nullcontext() if not self.discrete else torch.no_grad()
        with grad:
            policy = lambda f: self.actor.sample(f.detach() if self.discrete else f)  # noqa: E731
            states, action = wm.rssm.imagine(policy, start, self.cfg.horizon)
            feat = wm.rssm.feature(states)  # (H+1, N, F)
            reward = wm.reward(feat[1:])  # (H, N)
            cont = wm.cont(feat[1:], mode=self.cfg.cont_mode)  # (H, N)
        disc = self.cfg.discount * cont
        weight = torch.cumprod(torch.cat([start_cont[None], disc[:-1]], 0), 0)  # (H, N)
        return feat, action, reward, cont, weight.detach()

    def targets(self, feat, reward, cont):
        """Critic values ``(H + 1, N)``, lambda-returns ``(H, N)`` and the critic's logits
        ``(H + 1, N, K)`` of a trajectory (None for continuous actions).

        Discrete actions: one critic forward gives both the logits the critic loss trains
        and the values (taken from detached logits: nothing backpropagates into them).
        Continuous actions: the values keep their gradient with respect to the features,
        through which the actor learns by dynamics backpropagation."""
        if not self.discrete:
            value = self.critic.value(feat)  # (H+1, N)
            ret = lambda_return(reward, cont, value[1:], self.cfg.discount, self.cfg.lam)
            return value, ret, None
        logits = self.critic.net(feat)  # (H+1, N, K), feat has no gradient here
        value = self.critic.twohot.mean(logits.detach())  # (H+1, N)
        ret = lambda_return(reward, cont, value[1:], self.cfg.discount, self.cfg.lam)
        return value, ret, logits

    def loss(self, wm, start: State, start_cont: torch.Tensor):
        """Actor and critic losses of one imagination batch.

        Returns:
            losses ``{"actor", "critic"}`` (scalars) and metrics (scalar tensors).
        """
        feat, action, reward, cont, weight = self.imagine(wm, start, start_cont)
        value, ret, logits = self.targets(feat, reward, cont)
        scale = self.retnorm.update(ret)
        dist = self.actor.dist(feat[:-1].detach() if self.discrete else feat[:-1])
        entropy = dist.entropy()  # (H, N)
        if self.discrete:
            adv = ((ret - value[:-1]) / scale).detach()
            objective = self.actor.log_prob(dist, action) * adv
        else:
            objective = (ret - value[:-1].detach()) / scale
        actor = -(weight * (objective + self.cfg.entropy * entropy)).mean()
        critic_loss = self.critic.loss(
            feat[:-1].detach(),
            ret.detach(),
            self.cfg.slowreg,
            logits=None if logits is None else logits[:-1],
        )
        critic = (weight * critic_loss).mean()
        reached = weight.sum().clamp(min=1e-6)  # imagined steps before a predicted end
        metrics = {
            "imag_return": ((weight * ret).sum() / reached).detach(),
            "imag_reward": ((weight * reward).sum() / reached).detach(),
            "value": value.mean().detach(),
            "actor_entropy": entropy.mean().detach(),
            "return_scale": scale.detach(),
        }
        return {"actor": actor, "critic": critic}, metrics

    def policy(self, feat: torch.Tensor, greedy: bool = False) -> torch.Tensor:
        """Actions ``(N, A)`` for model features ``(N, F)``."""
        return self.actor.sample(feat, greedy)

    def values(self, feat: torch.Tensor) -> dict[str, torch.Tensor]:
        """``{"v"}`` ``(N,)`` for logging at chosen states."""
        return {"v": self.critic.value(feat)}
