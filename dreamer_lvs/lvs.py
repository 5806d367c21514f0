"""Last-visit sampling (LVS) inside Dreamer's imagination.

The paper (Algorithm 1, typo corrected) splits each Monte Carlo return at the last visit
of the state it starts from: the revisit part ``rv`` (rewards up to the last visit) is
learned at every step, the last-visit part ``lv`` only at steps whose state is never
visited again. Dreamer learns from short imagined windows bootstrapped at their end, so
here the split happens inside each window of ``H`` steps: the return of step t is the
n-step return to the window end ``G_t = r_{t+1} + gamma c_{t+1} G_{t+1}``,
``G_H = V(s_H)`` (lambda = 1 inside the window, as the paper's Monte Carlo targets), and
revisits are detected among the window's states (optionally including ``s_H``) from the
world model's latents (``revisit.py``).

The critic is dual (``Q_rv``, ``Q_lv`` per discrete action). By default
(``lvs.source=replay``, ``lvs.act=q``) it learns from the replayed real windows
(:func:`replay_targets`) and the agent acts epsilon-greedy on ``Q = Q_rv + Q_lv``; with
``lvs.act=actor`` Dreamer's actor follows ``Q`` over all actions in imagination,
normalised like Dreamer's advantages, with Dreamer's entropy bonus.

Shape legend: H horizon, N start states, F feature, A actions, S latent groups,
K classes.
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import nn

from dreamer_lvs.critics import QCritic, ReturnNorm
from dreamer_lvs.networks import Actor
from dreamer_lvs.revisit import same_state
from dreamer_lvs.rssm import State


class WindowTargets(NamedTuple):
    """LVS targets of imagined windows.

    Attributes:
        ret: ``(H, N)`` n-step returns ``G_t`` to the window end (bootstrapped).
        rv: ``(H, N)`` revisit targets ``G_t - G_{t_lv(t)}`` (0 at a last visit).
        lv: ``(H, N)`` last-visit targets ``G_t`` where ``lv_mask``, else 0.
        lv_mask: ``(H, N)`` bool, steps that train ``Q_lv`` (last visits, minus the final
            ``lv_margin`` steps of the window).
        last_index: ``(H, N)`` int, ``t_lv(t)`` (``H`` when the revisit is ``s_H``).
    """

    ret: torch.Tensor
    rv: torch.Tensor
    lv: torch.Tensor
    lv_mask: torch.Tensor
    last_index: torch.Tensor


def window_targets(
    reward: torch.Tensor,
    cont: torch.Tensor,
    same: torch.Tensor,
    bootstrap: torch.Tensor,
    discount: float = 1.0,
    bootstrap_revisit: bool = True,
    lv_margin: int = 0,
) -> WindowTargets:
    """Split the returns of imagined windows at the last visit of each state.

    For states ``s_0 .. s_H`` and actions ``a_0 .. a_{H-1}``:

    - ``G_t = r_{t+1} + discount * c_{t+1} * G_{t+1}``, ``G_H = bootstrap``;
    - ``t_lv(t)`` is the largest ``i > t`` (``i <= H - 1``, or ``<= H`` with
      ``bootstrap_revisit``) with ``same[t, i]`` and ``s_i`` reached (no predicted
      termination before it: the running product of ``cont`` above 0.5), else ``t``;
    - ``rv(t) = G_t - G_{t_lv(t)}``; ``lv(t) = G_t`` where ``t_lv(t) == t``.

    At gamma = 1, ``rv(t)`` is the sum of the rewards from t up to the last visit and
    ``rv(t) + G_{t_lv(t)} = G_t``: the paper's split of Theorem 3.

    Args:
        reward: ``(H, N)`` ``r_{t+1}``, the reward on arriving in ``s_{t+1}``.
        cont: ``(H, N)`` ``c_{t+1}`` in [0, 1], 0 where ``s_{t+1}`` is terminal.
        same: ``(H + 1, H + 1, N)`` bool, ``same[t, i]``: ``s_i`` is the state ``s_t``.
        bootstrap: ``(N,)`` value of ``s_H``.
        discount: gamma.
        bootstrap_revisit: whether a return to ``s_t`` at ``s_H`` counts as a revisit.
        lv_margin: steps ``t >= H - lv_margin`` do not train ``Q_lv``.

    Returns:
        :class:`WindowTargets`.
    """
    H, N = reward.shape
    if cont.shape != (H, N) or same.shape != (H + 1, H + 1, N) or bootstrap.shape != (N,):
        raise ValueError(
            f"window_targets: reward {tuple(reward.shape)}, cont {tuple(cont.shape)}, "
            f"same {tuple(same.shape)}, bootstrap {tuple(bootstrap.shape)} disagree"
        )
    rets = [bootstrap]
    for t in range(H - 1, -1, -1):
        rets.append(reward[t] + discount * cont[t] * rets[-1])
    full = torch.stack(rets[::-1], 0)  # (H+1, N): G_0 .. G_H
    alive = torch.cat([torch.ones_like(cont[:1]), torch.cumprod(cont, 0)], 0) > 0.5  # (H+1, N)
    time = torch.arange(H + 1, device=reward.device)
    later = time[None, :] > time[:, None]  # (H+1, H+1): i > t
    if not bootstrap_revisit:
        later = later & (time[None, :] < H)
    revisit = same[:H] & later[:H, :, None] & alive[None, :, :]  # (H, H+1, N)
    index = torch.where(revisit, time[None, :, None], -1).amax(1)  # (H, N)
    own = time[:H, None].expand(H, N)
    last_index = torch.where(index >= 0, index, own)  # (H, N)
    ret = full[:H]  # (H, N)
    at_last = full.gather(0, last_index)  # (H, N): G_{t_lv(t)}
    last = last_index == own
    lv_mask = last & (own < H - lv_margin)
    rv = ret - at_last
    lv = torch.where(lv_mask, ret, torch.zeros_like(ret))
    return WindowTargets(ret=ret, rv=rv, lv=lv, lv_mask=lv_mask, last_index=last_index)


class ReplayTargets(NamedTuple):
    """LVS targets of replayed real windows (``lvs.source=replay``).

    Attributes:
        ret, rv, lv: ``(B, T - 1)`` targets of the actions taken in ``s_0 .. s_{T-2}``.
        lv_mask: ``(B, T - 1)`` bool, steps that train ``Q_lv``.
        trained: ``(B, T - 1)`` bool, steps with a real transition (trains ``Q_rv``).
        last_index: ``(B, T - 1)`` int, ``t_lv(t)``.
    """

    ret: torch.Tensor
    rv: torch.Tensor
    lv: torch.Tensor
    lv_mask: torch.Tensor
    trained: torch.Tensor
    last_index: torch.Tensor


def replay_targets(
    reward: torch.Tensor,
    terminal: torch.Tensor,
    first: torch.Tensor,
    same: torch.Tensor,
    value: torch.Tensor,
    discount: float = 1.0,
    lv_margin: int = 0,
) -> ReplayTargets:
    """The paper's Algorithm 1 on replayed windows of real steps, bootstrapped at ends.

    Step t holds ``s_t``; the action taken in it led to step t + 1, whose ``reward`` and
    ``terminal`` flag belong to that transition. A window may hold several episodes
    (``first`` marks their starts); a step whose successor starts a new episode is the
    final state of its episode. Returns run backwards:
    ``G_t = r_{t+1} + discount (1 - terminal_{t+1}) G_{t+1}`` while the episode goes on;
    at the last step of the window and at a final state ``G_t = V(s_t)`` (0 if terminal).
    ``t_lv(t)`` is the last step ``i > t`` of the same episode in the window with
    ``same[t, i]`` (a final or window-end state counts, a terminal one does not), else t.
    Then
    ``rv(t) = G_t - G_{t_lv(t)}`` and ``lv(t) = G_t`` at last visits.

    Args:
        reward, terminal, first: ``(B, T)`` from the replay (``terminal``, ``first`` bool).
        same: ``(T, T, B)`` bool, the revisit decisions of the window's states.
        value: ``(B, T)`` bootstrap values ``V(s_t)``.
        discount: gamma.
        lv_margin: steps ``t >= T - 1 - lv_margin`` do not train ``Q_lv``.

    Returns:
        :class:`ReplayTargets`.
    """
    B, T = reward.shape
    if terminal.shape != (B, T) or first.shape != (B, T) or same.shape != (T, T, B):
        raise ValueError(
            f"replay_targets: reward {tuple(reward.shape)}, terminal {tuple(terminal.shape)}, "
            f"first {tuple(first.shape)}, same {tuple(same.shape)} disagree"
        )
    moves = ~first[:, 1:]  # (B, T-1): a real transition s_t -> s_{t+1}
    cont = 1.0 - terminal.float()
    end_value = torch.where(terminal, torch.zeros_like(value), value)  # (B, T)
    rets = [end_value[:, -1]]
    for t in range(T - 2, -1, -1):
        step = reward[:, t + 1] + discount * cont[:, t + 1] * rets[-1]
        rets.append(torch.where(moves[:, t], step, end_value[:, t]))
    full = torch.stack(rets[::-1], 1)  # (B, T)
    episode = first.long().cumsum(1)  # (B, T)
    time = torch.arange(T, device=reward.device)
    later = time[None, :] > time[:, None]  # (T, T)
    # A terminal state takes no action and has no value: it is never a revisit of s_t.
    same_episode = episode[:, :, None] == episode[:, None, :]  # (B, T, T)
    revisit = same.permute(2, 0, 1) & later[None] & same_episode & ~terminal[:, None, :]
    index = torch.where(revisit, time[None, None, :], -1).amax(-1)  # (B, T)
    own = time[None, :].expand(B, T)
    last_index = torch.where(index >= 0, index, own)
    at_last = full.gather(1, last_index)
    rv = full - at_last
    last = (last_index == own)[:, :-1] & moves & (own[:, :-1] < T - 1 - lv_margin)
    ret = full[:, :-1]
    lv = torch.where(last, ret, torch.zeros_like(ret))
    return ReplayTargets(ret, rv[:, :-1], lv, last, moves, last_index[:, :-1])


def self_loops(same: torch.Tensor) -> torch.Tensor:
    """``(T - 1, N)`` bool: step t's action left the state unchanged (``s_{t+1}`` is
    ``s_t``, e.g. a wall bump), from ``same`` ``(T, T, N)``."""
    return torch.diagonal(same, offset=1, dim1=0, dim2=1).transpose(0, 1)


def greedy_probs(q: torch.Tensor, tie: float = 0.0) -> torch.Tensor:
    """``(..., A)`` greedy probabilities of values ``q`` ``(..., A)``: the argmax one-hot
    (first maximum) for ``tie == 0``, else uniform over the actions within ``tie`` of the
    largest value."""
    if tie <= 0:
        return torch.nn.functional.one_hot(q.argmax(-1), q.shape[-1]).to(q.dtype)
    near = (q >= q.max(-1, keepdim=True).values - tie).to(q.dtype)  # (..., A)
    return near / near.sum(-1, keepdim=True)


def explore_rate(initial: float, final: float, steps: int, step: int) -> float:
    """The behaviour's exploration rate at env step ``step``: ``initial`` decayed linearly
    to ``final`` over ``steps`` env steps, then ``final``; ``initial`` when ``steps`` is 0."""
    if steps <= 0:
        return initial
    return initial + (final - initial) * min(1.0, max(step, 0) / steps)


class LVSBehavior(nn.Module):
    """LVS's dual critic, acting greedy on it (``lvs.act=q``) or through Dreamer's actor.

    Args:
        feat: RSSM feature size F.
        actions: number of discrete actions A (LVS needs discrete actions).
        discrete: must be True.
        model_cfg: a ``ModelConfig``.
        cfg: a ``BehaviorConfig`` (discount, entropy, slow critic, ...).
        lvs_cfg: an ``LVSConfig`` (revisit test, horizon, start states).
    """

    def __init__(self, feat: int, actions: int, discrete: bool, model_cfg, cfg, lvs_cfg):
        super().__init__()
        if not discrete:
            raise ValueError("method lvs needs a discrete action space (Q per action)")
        self.cfg, self.lvs, self.discrete = cfg, lvs_cfg, True
        self.unimix = model_cfg.unimix
        units, layers = model_cfg.units, model_cfg.mlp_layers
        self.actor = Actor(feat, actions, True, units, layers, model_cfg.unimix)
        self.critic = QCritic(feat, actions, units, layers, model_cfg.bins)
        self.retnorm = ReturnNorm(cfg.retnorm_decay)
        self.explore = lvs_cfg.explore  # the current rate: set_step follows the schedule

    def set_step(self, step: int) -> None:
        """Follow the exploration schedule (``lvs.explore`` -> ``lvs.explore_final``)."""
        lv = self.lvs
        self.explore = explore_rate(lv.explore, lv.explore_final, lv.explore_steps, step)

    @property
    def horizon(self) -> int:
        return self.lvs.horizon or self.cfg.horizon

    def imagine(self, wm, start: State, start_cont: torch.Tensor):
        """Imagined windows from (a subset of) ``start``; like ``ImagBehavior.imagine``
        plus the prior latent logits ``(H + 1, N, S, K)`` of every state (the start
        state's included) for revisit detection."""
        n = start_cont.shape[0]
        if self.lvs.starts and self.lvs.starts < n:
            pick = torch.randperm(n, device=start_cont.device)[: self.lvs.starts]
            start = {k: v[pick] for k, v in start.items()}
            start_cont = start_cont[pick]
        with torch.no_grad():
            states, action = wm.rssm.imagine(self.policy, start, self.horizon)
            feat = wm.rssm.feature(states)  # (H+1, N, F)
            reward = wm.reward(feat[1:])  # (H, N)
            cont = wm.cont(feat[1:], mode=self.cfg.cont_mode)  # (H, N)
            # Revisit detection compares every state on prior logits: the start state is a
            # posterior, so its logits are replaced by the prior's at its deter state.
            logits = states["logits"].clone()  # (H+1, N, S, K)
            logits[0] = wm.rssm.prior_logits(start["deter"]).to(logits.dtype)
        disc = self.cfg.discount * cont
        weight = torch.cumprod(torch.cat([start_cont[None], disc[:-1]], 0), 0)  # (H, N)
        return feat, action, reward, cont, weight.detach(), logits

    uses_replay = True  # loss() also takes the replayed batch, its posterior and embeddings

    def loss(self, wm, start: State, start_cont: torch.Tensor, batch=None, post=None, embed=None):
        """Actor and critic losses of one update.

        ``lvs.source=imagination``: both from imagined windows (:func:`window_targets`).
        ``lvs.source=replay``: the critic from the replayed real windows
        (:func:`replay_targets`, revisits from ``lvs.revisit``, e.g. the oracle keys), the
        actor from imagination on the critic's ``Q``.
        """
        if self.lvs.source == "replay":
            return self._replay_loss(wm, start, start_cont, batch, post, embed)
        feat, action, reward, cont, weight, logits = self.imagine(wm, start, start_cont)
        lv = self.lvs
        hidden = self.critic.hidden(feat[:-1])  # torso of s_0 .. s_{H-1}, with gradients
        with torch.no_grad():
            same = same_state(logits, lv.revisit, lv.threshold, unimix=self.unimix)
            last_hidden = self.critic.hidden(feat[-1:])  # s_H: bootstrap only
            both = {p: torch.cat([hidden[p].detach(), last_hidden[p]], 0) for p in hidden}
            q_rv, q_lv = self.critic.q_from_hidden(both)  # (H+1, N, A) each
            q = q_rv + q_lv
            value = (self.behaviour_probs(feat, q) * q).sum(-1)  # (H+1, N)
            tg = window_targets(
                reward.float(),
                cont.float(),
                same,
                value[-1],
                self.cfg.discount,
                lv.bootstrap_revisit,
                lv.lv_margin,
            )
            prior_mask = self_loops(same) if lv.prior_at == "self_loop" else None  # (H, N)
        actor, entropy = None, None
        if lv.act == "actor":  # with act=q the actor does not act: nothing to train
            scale = self.retnorm.update(tg.ret)  # the actor's return normalisation
            actor, entropy = self._actor_loss(feat[:-1], q[:-1], scale, weight)
        critic_loss = self.critic.loss(
            feat[:-1],
            action,
            tg.rv,
            tg.lv,
            tg.lv_mask,
            self.cfg.slowreg,
            hidden=hidden,
            lv_prior=lv.lv_prior,
            prior_mask=prior_mask,
        )
        critic = (weight * critic_loss).mean()
        reached = weight.sum().clamp(min=1e-6)
        taken = action.argmax(-1, keepdim=True)
        metrics = {
            "imag_return": ((weight * tg.ret).sum() / reached).detach(),
            "imag_reward": ((weight * reward).sum() / reached).detach(),
            "value": value.mean().detach(),
            "q_rv": q_rv[:-1].gather(-1, taken).mean().detach(),
            "q_lv": q_lv[:-1].gather(-1, taken).mean().detach(),
            "last_visit_fraction": tg.lv_mask.float().mean().detach(),
        }
        if entropy is not None:
            metrics["actor_entropy"] = entropy.mean().detach()
            metrics["return_scale"] = scale.detach()
        return {"actor": actor, "critic": critic}, metrics

    def _actor_loss(self, feat, q, scale, weight):
        """All-action policy gradient on ``Q`` ``(H, N, A)`` at states ``feat`` ``(H, N, F)``,
        normalised by ``scale``, plus the entropy bonus; returns (loss, entropy ``(H, N)``)."""
        dist = self.actor.dist(feat)
        entropy = dist.entropy()  # (H, N)
        value = (dist.probs.detach() * q).sum(-1, keepdim=True)  # (H, N, 1)
        adv = ((q - value) / scale).detach()  # (H, N, A)
        objective = (dist.probs * adv).sum(-1)  # (H, N)
        return -(weight * (objective + self.cfg.entropy * entropy)).mean(), entropy

    def _replay_loss(self, wm, start, start_cont, batch, post, embed):
        lv = self.lvs
        feat = wm.rssm.feature(post).detach()  # (B, T, F) posterior features
        B, T = feat.shape[:2]
        hidden = self.critic.hidden(feat[:, :-1])  # states that took an action in the window
        with torch.no_grad():
            if lv.revisit == "oracle":
                if "revisit" not in batch:
                    raise ValueError("lvs.revisit=oracle needs a world with info['revisit_key']")
                same = same_state(None, "oracle", keys=batch["revisit"].T)  # (T, T, B)
            elif lv.revisit == "embed":  # embed: (B, T, E), the world model's encoding
                same = same_state(None, "embed", lv.threshold, embed=embed.transpose(0, 1))
            else:
                logits = post["logits"].transpose(0, 1)  # (T, B, S, K)
                same = same_state(logits, lv.revisit, lv.threshold, unimix=self.unimix)
            last_hidden = self.critic.hidden(feat[:, -1:])
            both = {p: torch.cat([hidden[p].detach(), last_hidden[p]], 1) for p in hidden}
            q_rv, q_lv = self.critic.q_from_hidden(both)  # (B, T, A)
            q = q_rv + q_lv  # (B, T, A)
            value = (self.behaviour_probs(feat, q) * q).sum(-1)  # (B, T)
            tg = replay_targets(
                batch["reward"].float(),
                batch["is_terminal"].bool(),
                batch["is_first"].bool(),
                same,
                value,
                self.cfg.discount,
                lv.lv_margin,
            )
            prior_mask = None
            if lv.prior_at == "self_loop":
                prior_mask = self_loops(same).T & tg.trained  # (B, T-1)
        action = batch["action"][:, 1:]  # (B, T-1): the action taken in s_t
        critic_loss = self.critic.loss(
            feat[:, :-1],
            action,
            tg.rv,
            tg.lv,
            tg.lv_mask,
            self.cfg.slowreg,
            hidden=hidden,
            lv_prior=lv.lv_prior,
            prior_mask=prior_mask,
        )
        critic = (tg.trained.float() * critic_loss).sum() / tg.trained.sum().clamp(min=1)
        taken = action.argmax(-1, keepdim=True)
        trained = tg.trained.float()
        metrics = {
            "imag_return": tg.ret.mean().detach(),
            "value": value.mean().detach(),
            "q_rv": (q_rv[:, :-1].gather(-1, taken).squeeze(-1) * trained).sum()
            / trained.sum().clamp(min=1),
            "q_lv": (q_lv[:, :-1].gather(-1, taken).squeeze(-1) * trained).sum()
            / trained.sum().clamp(min=1),
            "last_visit_fraction": tg.lv_mask.float().sum() / trained.sum().clamp(min=1),
        }
        actor = None
        if lv.act == "actor":
            # The actor in imagination, on the critic's Q (no targets needed there). With
            # act=q nothing imagines: the critic learns from the replay, and Q acts.
            scale = self.retnorm.update(tg.ret[tg.trained] if tg.trained.any() else tg.ret)
            ifeat, _, reward, _, weight, _ = self.imagine(wm, start, start_cont)
            with torch.no_grad():
                q_rv_i, q_lv_i = self.critic.q(ifeat[:-1])
                q_i = q_rv_i + q_lv_i  # (H, N, A)
            actor, entropy = self._actor_loss(ifeat[:-1], q_i, scale, weight)
            metrics["actor_entropy"] = entropy.mean().detach()
            metrics["return_scale"] = scale.detach()
            metrics["imag_reward"] = (
                (weight * reward).sum() / weight.sum().clamp(min=1e-6)
            ).detach()
        return {"actor": actor, "critic": critic}, metrics

    def _target_probs(
        self, feat: torch.Tensor, q: torch.Tensor | None = None, tie: float = 0.0
    ) -> torch.Tensor:
        """``(..., A)``: the actor's probabilities (``lvs.act=actor``) or the greedy policy
        of ``Q_rv + Q_lv`` (``lvs.act=q``, the paper's Q-based agents; ``q`` ``(..., A)``
        when the caller already has it): the argmax one-hot, or with ``tie > 0`` uniform
        over the actions within ``tie`` of the largest value."""
        if self.lvs.act == "q":
            if q is None:
                q_rv, q_lv = self.critic.q(feat)
                q = q_rv + q_lv
            return greedy_probs(q.float(), tie)
        return self.actor.dist(feat).probs

    def behaviour_probs(self, feat: torch.Tensor, q: torch.Tensor | None = None) -> torch.Tensor:
        """``(..., A)`` action probabilities of the behaviour policy: the acting policy
        mixed with the exploration rate of uniform (``lvs.explore``, the paper's rate, or
        its schedule), so that every action's ``Q`` keeps being trained. The critic learns
        this policy's values."""
        probs = self._target_probs(feat, q, self.lvs.tie)
        eps = self.explore
        return (1 - eps) * probs + eps / probs.shape[-1]

    def policy(self, feat: torch.Tensor, greedy: bool = False) -> torch.Tensor:
        """Actions ``(N, A)`` for model features ``(N, F)``: greedy, or sampled from the
        behaviour policy (imagination and training episodes)."""
        if self.lvs.act == "actor" and (greedy or not self.explore):
            return self.actor.sample(feat, greedy)
        probs = self._target_probs(feat) if greedy else self.behaviour_probs(feat)
        index = probs.argmax(-1) if greedy else torch.distributions.Categorical(probs).sample()
        return torch.nn.functional.one_hot(index, probs.shape[-1]).float()

    def values(self, feat: torch.Tensor) -> dict[str, torch.Tensor]:
        """``{"q_rv", "q_lv"}`` ``(N, A)`` for logging at chosen states."""
        q_rv, q_lv = self.critic.q(feat)
        return {"q_rv": q_rv, "q_lv": q_lv}
