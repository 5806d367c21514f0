"""Critics: DreamerV3's two-hot state-value critic with a slow EMA copy, LVS's dual
action-value critic (Q_rv, Q_lv), and the return normaliser (EMA of the 5th-95th
percentile range).

Shape legend: H horizon, N start states, F feature, A actions, K bins, U torso width.
"""

from __future__ import annotations

import copy

import torch
from torch import nn

from dreamer_lvs.networks import Head, TwoHot


class SlowCopy(nn.Module):
    """A critic ``net`` with its slow EMA copy ``slow`` (DreamerV3's slow critic)."""

    net: nn.Module
    slow: nn.Module

    @torch.no_grad()
    def update_slow(self, fraction: float) -> None:
        for slow, fast in zip(self.slow.parameters(), self.net.parameters(), strict=True):
            slow.lerp_(fast, fraction)

    @torch.no_grad()
    def sync_slow(self) -> None:
        """Make the slow copy equal to the critic (after the critic is (re)initialised)."""
        self.slow.load_state_dict(self.net.state_dict())


class Critic(SlowCopy):
    """``v(s)`` as a two-hot distribution over symlog bins, plus a slow copy.

    The slow copy follows the critic by ``slow = (1 - fraction) * slow + fraction * fast``
    after each update and regularises it (DreamerV3's ``slowreg``).
    """

    def __init__(self, feat: int, units: int, layers: int, bins: int = 255):
        super().__init__()
        self.net = Head(feat, bins, units, layers, zero_init=True)
        self.slow = copy.deepcopy(self.net).requires_grad_(False)
        self.twohot = TwoHot(bins)

    def value(self, feat: torch.Tensor) -> torch.Tensor:
        # feat: (..., F) -> (...)
        return self.twohot.mean(self.net(feat))

    def slow_value(self, feat: torch.Tensor) -> torch.Tensor:
        # feat: (..., F) -> (...)
        return self.twohot.mean(self.slow(feat))

    def loss(
        self,
        feat: torch.Tensor,
        target: torch.Tensor,
        slowreg: float,
        logits: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """``(...)`` NLL of ``target`` plus ``slowreg`` x NLL of the slow critic's mean;
        ``logits`` ``(..., K)`` are ``self.net(feat)`` when the caller already has them."""
        logits = self.net(feat) if logits is None else logits
        loss = self.twohot.nll(logits, target.detach())
        if slowreg:
            loss = loss + slowreg * self.twohot.nll(logits, self.slow_value(feat).detach())
        return loss


class QCritic(SlowCopy):
    """LVS's dual critic: ``Q_rv(s, a)`` and ``Q_lv(s, a)`` for every discrete action, each
    a two-hot distribution over symlog bins (the head type of Dreamer's critic), each with
    its slow copy. ``Q = Q_rv + Q_lv`` is the action value the actor follows.

    Cost: each head's torso runs once per state (:meth:`hidden`); the all-action output
    (``A x K`` logits) is only evaluated without gradients, and the loss evaluates the
    ``K`` logits of the taken action alone (one product per action over its samples).
    """

    PARTS = ("rv", "lv")

    def __init__(self, feat: int, actions: int, units: int, layers: int, bins: int = 255):
        super().__init__()
        self.actions, self.bins = actions, bins
        self.net = nn.ModuleDict(
            {p: Head(feat, actions * bins, units, layers, zero_init=True) for p in self.PARTS}
        )
        self.slow = copy.deepcopy(self.net).requires_grad_(False)
        self.twohot = TwoHot(bins)

    def hidden(self, feat: torch.Tensor, slow: bool = False) -> dict[str, torch.Tensor]:
        """Torso outputs ``{part: (..., U)}`` of features ``(..., F)``."""
        nets = self.slow if slow else self.net
        return {p: nets[p].mlp(feat) for p in self.PARTS}

    def q_from_hidden(
        self, hidden: dict[str, torch.Tensor], slow: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """``(Q_rv, Q_lv)``, each ``(..., A)``, from :meth:`hidden` outputs."""
        nets = self.slow if slow else self.net
        out = []
        for p in self.PARTS:
            h = hidden[p]
            logits = nets[p].out(h).view(*h.shape[:-1], self.actions, self.bins)
            out.append(self.twohot.mean(logits))
        return out[0], out[1]

    def q(self, feat: torch.Tensor, slow: bool = False) -> tuple[torch.Tensor, torch.Tensor]:
        """``(Q_rv, Q_lv)``, each ``(..., A)``, for features ``(..., F)``."""
        return self.q_from_hidden(self.hidden(feat, slow), slow)

    def taken_logits(
        self, head: Head, h: torch.Tensor, index: torch.Tensor, gather: bool | None = None
    ) -> torch.Tensor:
        """``(..., K)`` logits of the taken actions ``index`` ``(...)`` from torso outputs
        ``h`` ``(..., U)``.

        ``gather`` (default: on accelerators) computes all actions' logits in one product
        and gathers, with no host synchronisation; otherwise (the CPU default) one matrix
        product per action over the samples that took it: A times fewer output products,
        one synchronisation per action. Both give the same values."""
        if gather is None:
            gather = h.device.type != "cpu"
        if gather:
            logits = head.out(h).view(*h.shape[:-1], self.actions, self.bins)  # (..., A, K)
            pick = index[..., None, None].expand(*index.shape, 1, self.bins)
            return logits.gather(-2, pick).squeeze(-2)
        weight = head.out.weight.view(self.actions, self.bins, -1)  # (A, K, U)
        bias = head.out.bias.view(self.actions, self.bins)  # (A, K)
        flat_h, flat_i = h.reshape(-1, h.shape[-1]), index.reshape(-1)
        out = flat_h.new_zeros(flat_h.shape[0], self.bins)
        for a in range(self.actions):
            rows = (flat_i == a).nonzero(as_tuple=True)[0]
            if rows.numel():
                logits = nn.functional.linear(flat_h[rows], weight[a], bias[a])
                out = out.index_copy(0, rows, logits.to(out.dtype))
        return out.view(*index.shape, self.bins)

    def loss(
        self,
        feat: torch.Tensor,
        action: torch.Tensor,
        rv: torch.Tensor,
        lv: torch.Tensor,
        lv_mask: torch.Tensor,
        slowreg: float,
        hidden: dict[str, torch.Tensor] | None = None,
        lv_prior: float = 0.0,
        prior_mask: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """``(...)`` NLL of the targets at the taken actions, plus the slow regulariser.

        Args:
            feat: ``(..., F)`` states; action: ``(..., A)`` one-hot taken actions.
            rv: ``(...)`` revisit targets (every step); lv: ``(...)`` last-visit targets,
                trained only where ``lv_mask`` ``(...)`` is True.
            hidden: :meth:`hidden` of ``feat``, when already computed (with gradients).
            lv_prior: weight of a pull of ``Q_lv`` towards 0 at revisit samples (where
                ``lv_mask`` is False): a prior for pairs ``(s, a)`` that are never a last
                visit (e.g. bumping into a wall), whose ``Q_lv`` would otherwise be
                whatever the network extrapolates. 0: the paper's masked estimator.
            prior_mask: ``(...)`` bool, where the pull applies instead (for example the
                self-loop samples only); it never applies at last-visit samples.
        """
        index = action.argmax(-1)  # (...)
        hidden = self.hidden(feat) if hidden is None else hidden
        if slowreg:
            with torch.no_grad():
                slow_hidden = self.hidden(feat, slow=True)
        total = 0.0
        for part, target, mask in (("rv", rv, None), ("lv", lv, lv_mask)):
            logits = self.taken_logits(self.net[part], hidden[part], index)  # (..., K)
            loss = self.twohot.nll(logits, target.detach())
            if slowreg:
                with torch.no_grad():
                    slow = self.taken_logits(self.slow[part], slow_hidden[part], index)
                    slow_mean = self.twohot.mean(slow)
                loss = loss + slowreg * self.twohot.nll(logits, slow_mean)
            if mask is None:
                total = total + loss
                continue
            total = total + loss * mask.float()
            if lv_prior:
                zero = self.twohot.nll(logits, torch.zeros_like(target))
                pull = ~mask.bool() if prior_mask is None else prior_mask.bool() & ~mask.bool()
                total = total + lv_prior * zero * pull.float()
        return total


class ReturnNorm(nn.Module):
    """EMA of the 5th and 95th return percentiles; ``scale = max(1, P95 - P5)``.

    DreamerV3 divides advantages by this scale, so small returns are not amplified.
    """

    def __init__(self, decay: float = 0.99, low: float = 0.05, high: float = 0.95):
        super().__init__()
        self.decay, self.q = decay, (low, high)
        self.register_buffer("low", torch.zeros(()))
        self.register_buffer("high", torch.zeros(()))

    @torch.no_grad()
    def update(self, returns: torch.Tensor) -> torch.Tensor:
        """Fold in a batch of returns ``(...)`` and give the current scale (a scalar)."""
        flat = returns.detach().float().flatten()
        qs = torch.quantile(flat, torch.tensor(self.q, device=flat.device))
        self.low.lerp_(qs[0], 1 - self.decay)
        self.high.lerp_(qs[1], 1 - self.decay)
        return self.scale()

    def scale(self) -> torch.Tensor:
        return torch.clamp(self.high - self.low, min=1.0)
