"""Critics: DreamerV3's two-hot state-value critic with a slow EMA copy, and the return
normaliser (EMA of the 5th-95th percentile range).

Shape legend: H horizon, N start states, F feature, K bins.
"""

from __future__ import annotations

import copy

import torch
from torch import nn

from dreamer_lvs.networks import Head, TwoHot


class Critic(nn.Module):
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

    def loss(self, feat: torch.Tensor, target: torch.Tensor, slowreg: float) -> torch.Tensor:
        """``(...)`` NLL of ``target`` plus ``slowreg`` x NLL of the slow critic's mean."""
        logits = self.net(feat)
        loss = self.twohot.nll(logits, target.detach())
        if slowreg:
            loss = loss + slowreg * self.twohot.nll(logits, self.slow_value(feat).detach())
        return loss

    @torch.no_grad()
    def update_slow(self, fraction: float) -> None:
        for slow, fast in zip(self.slow.parameters(), self.net.parameters(), strict=True):
            slow.lerp_(fast, fraction)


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
