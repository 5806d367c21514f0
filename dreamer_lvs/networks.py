"""Building blocks of DreamerV3: MLPs, CNN encoder and decoder, two-hot and action heads.

Shape legend (see also ``docs/tensor_shapes.md``): N flattened batch, B batch, T time,
C channels, H/W image height and width, F feature size, A actions, K bins.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn


def symlog(x: torch.Tensor) -> torch.Tensor:
    """``sign(x) log(1 + |x|)``: compresses large magnitudes, identity near zero."""
    return torch.sign(x) * torch.log1p(torch.abs(x))


def symexp(x: torch.Tensor) -> torch.Tensor:
    """Inverse of :func:`symlog`."""
    return torch.sign(x) * torch.expm1(torch.abs(x))


class MLP(nn.Sequential):
    """``layers`` x (Linear, LayerNorm, SiLU); with ``layers=0`` it is the identity."""

    def __init__(self, inp: int, units: int, layers: int):
        mods: list[nn.Module] = []
        for i in range(layers):
            mods += [nn.Linear(inp if i == 0 else units, units, bias=False), nn.LayerNorm(units)]
            mods.append(nn.SiLU())
        super().__init__(*mods)
        self.out_dim = units if layers else inp


class ChannelNorm(nn.LayerNorm):
    """LayerNorm over the channel axis of an ``(N, C, H, W)`` tensor.

    With ``channels_last`` memory the permuted view is contiguous, so no copy is made.
    """

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return super().forward(x.permute(0, 2, 3, 1)).permute(0, 3, 1, 2)


def conv_stages(image_size: int) -> int:
    """Number of stride-2 stages that take ``image_size`` down to 4-6 pixels (64 -> 4)."""
    stages = 0
    size = image_size
    while size > 6:
        if size % 2:
            raise ValueError(f"image size {image_size} must halve evenly down to <= 6 pixels")
        size //= 2
        stages += 1
    if stages == 0:
        raise ValueError(f"image size {image_size} is too small (need >= 8)")
    return stages


class ConvEncoder(nn.Module):
    """Kernel 4, stride 2 convolutions with channel LayerNorm and SiLU, down to ~4x4.

    Channels double per stage from ``depth``: 24 -> 48 -> 96 -> 192 for depth 24 at 64x64.
    Input uint8-range images ``(N, C, H, W)`` are scaled to ``[-0.5, 0.5]``.
    """

    def __init__(self, channels: int, image_size: int, depth: int):
        super().__init__()
        self.stages = conv_stages(image_size)
        mods: list[nn.Module] = []
        inp = channels
        for i in range(self.stages):
            out = depth * 2**i
            mods += [nn.Conv2d(inp, out, 4, 2, 1, bias=False), ChannelNorm(out), nn.SiLU()]
            inp = out
        self.net = nn.Sequential(*mods)
        self.final = image_size // 2**self.stages
        self.out_dim = inp * self.final**2

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        # image: (N, C, H, W) float in [0, 255] -> (N, F)
        x = image.to(memory_format=torch.channels_last) / 255.0 - 0.5
        return self.net(x).flatten(1)


class ConvDecoder(nn.Module):
    """Mirror of :class:`ConvEncoder` with transposed convolutions; predicts the mean image
    in the encoder's ``[-0.5, 0.5]`` scale (the loss is the summed squared error)."""

    def __init__(self, feat: int, channels: int, image_size: int, depth: int):
        super().__init__()
        stages = conv_stages(image_size)
        self.final = image_size // 2**stages
        self.top = depth * 2 ** (stages - 1)
        self.linear = nn.Linear(feat, self.top * self.final**2)
        mods: list[nn.Module] = []
        inp = self.top
        for i in reversed(range(stages)):
            last = i == 0
            out = channels if last else depth * 2 ** (i - 1)
            mods.append(nn.ConvTranspose2d(inp, out, 4, 2, 1, bias=last))
            if not last:
                mods += [ChannelNorm(out), nn.SiLU()]
            inp = out
        self.net = nn.Sequential(*mods)

    def forward(self, feat: torch.Tensor) -> torch.Tensor:
        # feat: (N, F) -> (N, C, H, W)
        x = self.linear(feat).view(-1, self.top, self.final, self.final)
        return self.net(x.contiguous(memory_format=torch.channels_last))


class TwoHot(nn.Module):
    """Two-hot categorical over ``bins`` values equally spaced in symlog space.

    The output layer of the owning head is zero-initialised, so initial predictions are 0.
    """

    def __init__(self, bins: int = 255, low: float = -20.0, high: float = 20.0):
        super().__init__()
        self.register_buffer("bins", torch.linspace(low, high, bins), persistent=False)

    def mean(self, logits: torch.Tensor) -> torch.Tensor:
        # logits: (..., K) -> (...)
        probs = torch.softmax(logits.float(), -1)
        return symexp((probs * self.bins).sum(-1))

    def target(self, value: torch.Tensor) -> torch.Tensor:
        # value: (...) -> two-hot weights (..., K) on the symlog scale
        y = symlog(value.float()).clamp(self.bins[0], self.bins[-1])
        k = torch.bucketize(y, self.bins, right=True).clamp(1, len(self.bins) - 1)
        lo, hi = self.bins[k - 1], self.bins[k]
        w_hi = ((y - lo) / (hi - lo)).clamp(0, 1)
        out = torch.zeros(*y.shape, len(self.bins), device=y.device)
        out.scatter_(-1, (k - 1).unsqueeze(-1), (1 - w_hi).unsqueeze(-1))
        out.scatter_add_(-1, k.unsqueeze(-1), w_hi.unsqueeze(-1))
        return out

    def nll(self, logits: torch.Tensor, value: torch.Tensor) -> torch.Tensor:
        # logits: (..., K), value: (...) -> (...) negative log-likelihood of the two-hot target
        return -(self.target(value) * torch.log_softmax(logits.float(), -1)).sum(-1)


def zero_linear(inp: int, out: int) -> nn.Linear:
    """A Linear layer with zero weights and bias (DreamerV3's reward and critic outputs)."""
    layer = nn.Linear(inp, out)
    nn.init.zeros_(layer.weight)
    nn.init.zeros_(layer.bias)
    return layer


class Head(nn.Module):
    """MLP torso and a linear output; ``zero_init`` for two-hot heads."""

    def __init__(self, feat: int, out: int, units: int, layers: int, zero_init: bool = False):
        super().__init__()
        self.mlp = MLP(feat, units, layers)
        self.out = (
            zero_linear(self.mlp.out_dim, out) if zero_init else nn.Linear(self.mlp.out_dim, out)
        )

    def forward(self, feat: torch.Tensor) -> torch.Tensor:
        return self.out(self.mlp(feat))


def unimix_probs(logits: torch.Tensor, unimix: float) -> torch.Tensor:
    """Softmax mixed with ``unimix`` of the uniform distribution (DreamerV3: 1%)."""
    probs = torch.softmax(logits.float(), -1)
    if unimix > 0:
        probs = (1 - unimix) * probs + unimix / probs.shape[-1]
    return probs


class Actor(nn.Module):
    """The policy: categorical with 1% unimix for discrete actions, or a bounded normal
    (tanh mean, std in ``[min_std, max_std]``) for continuous ones in ``[-1, 1]``.

    Args:
        feat: model state feature size.
        actions: number of discrete actions, or the dimension of a continuous action.
        discrete: which of the two.
    """

    def __init__(
        self,
        feat: int,
        actions: int,
        discrete: bool,
        units: int,
        layers: int,
        unimix: float = 0.01,
        min_std: float = 0.1,
        max_std: float = 1.0,
    ):
        super().__init__()
        self.discrete, self.actions, self.unimix = discrete, actions, unimix
        self.min_std, self.max_std = min_std, max_std
        self.head = Head(feat, actions if discrete else 2 * actions, units, layers)

    def dist(self, feat: torch.Tensor) -> torch.distributions.Distribution:
        # feat: (N, F) -> a distribution with batch shape (N,) (event (A,) if continuous)
        out = self.head(feat).float()
        if self.discrete:
            return torch.distributions.Categorical(probs=unimix_probs(out, self.unimix))
        mean, std = out.chunk(2, -1)
        std = (self.max_std - self.min_std) * torch.sigmoid(std + 2.0) + self.min_std
        normal = torch.distributions.Normal(torch.tanh(mean), std)
        return torch.distributions.Independent(normal, 1)

    def sample(self, feat: torch.Tensor, greedy: bool = False) -> torch.Tensor:
        """Actions as the model consumes them: one-hot ``(N, A)`` or clipped ``(N, A)``."""
        dist = self.dist(feat)
        if self.discrete:
            index = dist.probs.argmax(-1) if greedy else dist.sample()
            return F.one_hot(index, self.actions).float()
        action = dist.mean if greedy else dist.rsample()
        return action.clamp(-1, 1)

    def log_prob(self, dist: torch.distributions.Distribution, action: torch.Tensor):
        # action: (N, A) one-hot or continuous -> (N,)
        if self.discrete:
            return dist.log_prob(action.argmax(-1))
        return dist.log_prob(action)


def count_parameters(module: nn.Module) -> int:
    """Number of trainable parameters."""
    return sum(p.numel() for p in module.parameters() if p.requires_grad)


def init_weights(module: nn.Module) -> None:
    """DreamerV3-style truncated-normal fan-average init for Linear and conv layers,
    skipping zero-initialised output layers."""
    for m in module.modules():
        if isinstance(m, nn.Linear | nn.Conv2d | nn.ConvTranspose2d):
            if torch.count_nonzero(m.weight) == 0:
                continue
            fan_in, fan_out = nn.init._calculate_fan_in_and_fan_out(m.weight)
            std = math.sqrt(1.0 / ((fan_in + fan_out) / 2)) / 0.87962566103423978
            nn.init.trunc_normal_(m.weight, 0.0, std, -2 * std, 2 * std)
            if m.bias is not None:
                nn.init.zeros_(m.bias)
