"""The recurrent state-space model of DreamerV3.

A state is a dict ``{"deter": (N, D), "stoch": (N, S, K), "logits": (N, S, K)}``: a
LayerNorm-GRU deterministic part and S groups of K-class categorical latents sampled with
straight-through gradients and 1% unimix. ``observe`` runs the posterior over replayed
sequences, ``imagine`` rolls the prior forward under a policy.

Shape legend: B batch, T time, N flattened batch, D deter, S groups, K classes, A action
size, E embedding size, F = D + S*K feature size.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
import torch.nn.functional as F
from torch import nn

from dreamer_lvs.networks import unimix_probs

State = dict[str, torch.Tensor]


class LayerNormGRU(nn.Module):
    """DreamerV3's GRU cell: one Linear over ``[x, h]``, LayerNorm, update-gate bias -1."""

    def __init__(self, inp: int, size: int):
        super().__init__()
        self.linear = nn.Linear(inp + size, 3 * size, bias=False)
        self.norm = nn.LayerNorm(3 * size)

    def forward(self, x: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
        # x: (N, I), h: (N, D) -> (N, D)
        parts = self.norm(self.linear(torch.cat([x, h], -1)))
        reset, cand, update = parts.chunk(3, -1)
        reset = torch.sigmoid(reset)
        cand = torch.tanh(reset * cand)
        update = torch.sigmoid(update - 1.0)
        return update * cand + (1 - update) * h


def _block(inp: int, out: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(inp, out, bias=False), nn.LayerNorm(out), nn.SiLU())


class RSSM(nn.Module):
    """Recurrent state-space model with discrete latents.

    Args:
        embed: size of the observation embedding E.
        action: size of the action vector A (one-hot for discrete actions).
        deter: GRU state size D.
        hidden: width of the input and output blocks.
        stoch: number of latent groups S.
        classes: classes per group K.
        unimix: uniform mixture of the latent distributions.
    """

    def __init__(
        self,
        embed: int,
        action: int,
        deter: int = 512,
        hidden: int = 512,
        stoch: int = 32,
        classes: int = 32,
        unimix: float = 0.01,
    ):
        super().__init__()
        self.deter, self.stoch, self.classes, self.unimix = deter, stoch, classes, unimix
        self.feat_dim = deter + stoch * classes
        self.img_in = _block(stoch * classes + action, hidden)
        self.gru = LayerNormGRU(hidden, deter)
        self.img_out = nn.Sequential(_block(deter, hidden), nn.Linear(hidden, stoch * classes))
        # The posterior block is Linear([deter, embed]) -> LayerNorm -> SiLU -> Linear, with
        # the Linear split in a deter part and an embed part, so that ``observe`` can
        # project all T embeddings in one matrix product before the sequential loop.
        self.obs_deter = nn.Linear(deter, hidden, bias=False)
        self.obs_embed = nn.Linear(embed, hidden, bias=False)
        self.obs_out = nn.Sequential(
            nn.LayerNorm(hidden), nn.SiLU(), nn.Linear(hidden, stoch * classes)
        )
        self.initial_deter = nn.Parameter(torch.zeros(deter))

    # ------------------------------------------------------------------ states

    def initial(self, n: int) -> State:
        """The learned initial state of ``n`` sequences (deter = tanh(w), stoch = prior mode)."""
        deter = torch.tanh(self.initial_deter).expand(n, -1)
        logits = self.prior_logits(deter)
        stoch = F.one_hot(logits.argmax(-1), self.classes).to(deter.dtype)
        return {"deter": deter, "stoch": stoch, "logits": logits}

    def feature(self, state: State) -> torch.Tensor:
        # state -> (..., F)
        stoch = state["stoch"].flatten(-2)
        return torch.cat([state["deter"], stoch.to(state["deter"].dtype)], -1)

    def prior_logits(self, deter: torch.Tensor) -> torch.Tensor:
        """Prior logits ``(..., S, K)`` of deter states ``(..., D)``."""
        return self.img_out(deter).view(*deter.shape[:-1], self.stoch, self.classes)

    def _sample(self, logits: torch.Tensor, greedy: bool = False) -> torch.Tensor:
        # logits: (N, S, K) -> straight-through one-hot sample (N, S, K)
        probs = unimix_probs(logits, self.unimix)
        if greedy:
            index = probs.argmax(-1)
        else:  # inverse-CDF sampling: much cheaper on CPU than torch.multinomial
            u = torch.rand(probs.shape[:-1], device=probs.device, dtype=probs.dtype)
            cdf = probs.cumsum(-1)
            index = (cdf < u.unsqueeze(-1)).sum(-1).clamp(max=self.classes - 1)
        one_hot = F.one_hot(index, self.classes).to(probs.dtype)
        return one_hot + probs - probs.detach()

    def _reset(
        self, state: State, action: torch.Tensor, is_first: torch.Tensor, init: State | None
    ) -> tuple[State, torch.Tensor]:
        """Replace the state by ``init`` (the initial state) and zero the action where
        ``is_first`` ``(N,)``; ``init`` is computed when not given."""
        init = self.initial(len(is_first)) if init is None else init
        state = {
            k: torch.where(is_first.view(-1, *[1] * (v.dim() - 1)), init[k].to(v.dtype), v)
            for k, v in state.items()
        }
        return state, torch.where(is_first.unsqueeze(-1), torch.zeros_like(action), action)

    # -------------------------------------------------------------- one step

    def img_step(self, state: State, action: torch.Tensor, greedy: bool = False) -> State:
        """Prior transition: ``(N, ...)`` state and ``(N, A)`` action -> next prior state."""
        x = self.img_in(torch.cat([state["stoch"].flatten(1).to(action.dtype), action], -1))
        deter = self.gru(x, state["deter"])
        logits = self.prior_logits(deter)
        return {"deter": deter, "stoch": self._sample(logits, greedy), "logits": logits}

    def obs_step(
        self,
        state: State,
        action: torch.Tensor,
        embed: torch.Tensor,
        is_first: torch.Tensor,
        greedy: bool = False,
        init: State | None = None,
        projected: torch.Tensor | None = None,
    ) -> tuple[State, State]:
        """Posterior step: previous state, the action that led here ``(N, A)``, the
        embedding ``(N, E)`` and ``is_first`` ``(N,)`` -> (posterior, prior).

        ``init`` (the initial state) and ``projected`` (``obs_embed(embed)``) may be given
        precomputed."""
        state, action = self._reset(state, action, is_first, init)
        prior = self.img_step(state, action, greedy)
        projected = self.obs_embed(embed) if projected is None else projected
        logits = self.posterior_logits(prior["deter"], projected)
        post = {"deter": prior["deter"], "stoch": self._sample(logits, greedy), "logits": logits}
        return post, prior

    def posterior_logits(self, deter: torch.Tensor, projected: torch.Tensor) -> torch.Tensor:
        """Posterior logits ``(N, S, K)`` from the deter state ``(N, D)`` and the projected
        embedding ``obs_embed(embed)`` ``(N, hidden)``."""
        x = self.obs_deter(deter) + projected
        return self.obs_out(x).view(-1, self.stoch, self.classes)

    # ------------------------------------------------------------- sequences

    def observe(
        self, embed: torch.Tensor, action: torch.Tensor, is_first: torch.Tensor, state: State
    ) -> tuple[State, State]:
        """Posterior and prior over sequences.

        Args:
            embed: ``(B, T, E)``.
            action: ``(B, T, A)``, the action that led into step t (zero at episode starts).
            is_first: ``(B, T)`` bool.
            state: the state before step 0, batch ``B``.

        Returns:
            (posterior, prior), each a dict of ``(B, T, ...)`` tensors.
        """
        B, T = embed.shape[:2]
        if action.shape[:2] != (B, T) or is_first.shape != (B, T):
            raise ValueError(
                f"observe: embed {tuple(embed.shape)}, action {tuple(action.shape)}, "
                f"is_first {tuple(is_first.shape)} disagree on (B, T)"
            )
        posts, priors = [], []
        init = self.initial(B)
        projected = self.obs_embed(embed)  # (B, T, hidden), one product for all steps
        for t in range(T):
            state, prior = self.obs_step(
                state,
                action[:, t],
                embed[:, t],
                is_first[:, t],
                init=init,
                projected=projected[:, t],
            )
            posts.append(state)
            priors.append(prior)
        stack = lambda states: {k: torch.stack([s[k] for s in states], 1) for k in states[0]}  # noqa: E731
        return stack(posts), stack(priors)

    def imagine(
        self, policy: Callable[[torch.Tensor], torch.Tensor], start: State, horizon: int
    ) -> tuple[State, torch.Tensor]:
        """Roll the prior ``horizon`` steps from ``start`` (batch N) under ``policy``.

        Returns:
            states: dict of ``(H + 1, N, ...)``, index 0 is ``start``.
            actions: ``(H, N, A)``, action h taken in state h.
        """
        states, actions = [start], []
        state = start
        for _ in range(horizon):
            action = policy(self.feature(state))
            state = self.img_step(state, action)
            states.append(state)
            actions.append(action)
        stacked = {k: torch.stack([s[k] for s in states], 0) for k in start}
        return stacked, torch.stack(actions, 0)

    # ------------------------------------------------------------------- loss

    def kl_loss(
        self, post: State, prior: State, free: float
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """DreamerV3's balanced KL with free bits on each term.

        Returns:
            dyn: ``(B, T)`` ``max(free, KL(sg(post) || prior))``, trains the prior.
            rep: ``(B, T)`` ``max(free, KL(post || sg(prior)))``, trains the encoder.
            kl: ``(B, T)`` the unclipped KL, for logging.
        """
        dyn = categorical_kl(post["logits"].detach(), prior["logits"], self.unimix)
        rep = categorical_kl(post["logits"], prior["logits"].detach(), self.unimix)
        return dyn.clamp(min=free), rep.clamp(min=free), rep.detach()


def categorical_kl(lhs: torch.Tensor, rhs: torch.Tensor, unimix: float) -> torch.Tensor:
    """``KL(p || q)`` summed over groups for unimixed categoricals.

    Args:
        lhs, rhs: logits ``(..., S, K)`` of p and q.

    Returns:
        ``(...)`` the KL in nats.
    """
    p = unimix_probs(lhs, unimix)
    q = unimix_probs(rhs, unimix)
    return (p * (torch.log(p) - torch.log(q))).sum((-2, -1))
