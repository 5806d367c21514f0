"""The world model: encoder, RSSM, decoder, reward and continue heads, and their loss.

Observations are a dict of named arrays: images ``(H, W, C)`` uint8 (any number of
channels; several image keys of the same size are stacked along channels) and vectors
``(d,)`` float (symlog-encoded in and symlog-decoded out). A Gymnasium ``Box`` space
becomes ``{"image": ...}`` or ``{"vector": ...}``; a ``Dict`` space keeps its keys.

Shape legend: B batch, T time, N flattened batch, C channels, H/W image size, E embedding,
F feature, K two-hot bins.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch
import torch.nn.functional as F
from einops import rearrange
from torch import nn

from dreamer_lvs.networks import MLP, ConvDecoder, ConvEncoder, Head, TwoHot, symlog, unimix_probs
from dreamer_lvs.rssm import RSSM, State


@dataclass(frozen=True)
class ObsSpec:
    """Names and shapes of the observation parts.

    Attributes:
        images: ``{name: (H, W, C)}`` uint8 images.
        vectors: ``{name: (d,)}`` float vectors.
    """

    images: dict[str, tuple[int, int, int]]
    vectors: dict[str, tuple[int]]

    @classmethod
    def from_space(cls, space: gym.Space) -> ObsSpec:
        """Split a Box or Dict observation space into image and vector parts."""
        parts = dict(space.spaces) if isinstance(space, gym.spaces.Dict) else {"obs": space}
        images, vectors = {}, {}
        for name, sub in parts.items():
            if not isinstance(sub, gym.spaces.Box):
                raise ValueError(f"observation part '{name}' must be a Box, got {sub}")
            if len(sub.shape) == 3 and sub.dtype == np.uint8:
                images["image" if name == "obs" else name] = tuple(sub.shape)
            elif len(sub.shape) == 1:
                vectors["vector" if name == "obs" else name] = tuple(sub.shape)
            else:
                raise ValueError(
                    f"observation part '{name}' must be an (H, W, C) uint8 image or a "
                    f"(d,) vector, got shape {sub.shape} dtype {sub.dtype}"
                )
        sizes = {shape[:2] for shape in images.values()}
        if len(sizes) > 1:
            raise ValueError(f"all images must have the same size, got {sorted(sizes)}")
        return cls(images, vectors)

    def split(self, obs) -> dict[str, np.ndarray]:
        """One observation from the environment as a dict of arrays keyed like the spec."""
        if not isinstance(obs, dict):
            key = next(iter(self.images or self.vectors))
            return {key: np.asarray(obs)}
        return {k: np.asarray(v) for k, v in obs.items()}

    @property
    def image_channels(self) -> int:
        return sum(shape[2] for shape in self.images.values())

    @property
    def image_size(self) -> int:
        return next(iter(self.images.values()))[0] if self.images else 0

    @property
    def vector_size(self) -> int:
        return sum(shape[0] for shape in self.vectors.values())


class WorldModel(nn.Module):
    """DreamerV3's world model.

    Args:
        obs: the observation spec.
        action_size: A, the size of the action vector the RSSM consumes.
        cfg: a :class:`dreamer_lvs.config.ModelConfig`.
    """

    def __init__(self, obs: ObsSpec, action_size: int, cfg):
        super().__init__()
        self.obs, self.cfg = obs, cfg
        embed = 0
        if obs.images:
            height, width, _ = next(iter(obs.images.values()))
            if height != width:
                raise ValueError(f"images must be square, got {height} x {width}")
            self.cnn = ConvEncoder(obs.image_channels, obs.image_size, cfg.cnn_depth)
            embed += self.cnn.out_dim
        if obs.vectors:
            self.mlp = MLP(obs.vector_size, cfg.units, cfg.mlp_layers)
            embed += self.mlp.out_dim
        self.rssm = RSSM(
            embed,
            action_size,
            cfg.deter,
            cfg.hidden,
            cfg.stoch,
            cfg.classes,
            cfg.unimix,
        )
        feat = self.rssm.feat_dim
        if obs.images:
            self.image_decoder = ConvDecoder(
                feat, obs.image_channels, obs.image_size, cfg.cnn_depth
            )
        if obs.vectors:
            self.vector_decoder = Head(feat, obs.vector_size, cfg.units, cfg.mlp_layers)
        self.reward_head = Head(feat, cfg.bins, cfg.units, cfg.mlp_layers, zero_init=True)
        self.cont_head = Head(feat, 1, cfg.units, cfg.mlp_layers)
        self.twohot = TwoHot(cfg.bins)

    # ------------------------------------------------------------- encoding

    def _images(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        # obs[k]: (N, H, W, C_k) uint8 -> (N, C, H, W) float, channels-last memory
        x = torch.cat([obs[k] for k in self.obs.images], -1)
        return x.float().permute(0, 3, 1, 2)

    def _vectors(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        # obs[k]: (N, d_k) -> (N, d)
        return torch.cat([obs[k].float() for k in self.obs.vectors], -1)

    def encode(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        """Embed observations with any leading dims ``(*lead, ...)`` -> ``(*lead, E)``."""
        key = next(iter(obs))
        lead = obs[key].shape[: obs[key].dim() - len(self._part_shape(key))]
        flat = {k: v.reshape(-1, *v.shape[len(lead) :]) for k, v in obs.items()}
        parts = []
        if self.obs.images:
            parts.append(self.cnn(self._images(flat)))
        if self.obs.vectors:
            parts.append(self.mlp(symlog(self._vectors(flat))))
        embed = torch.cat(parts, -1)
        return embed.reshape(*lead, embed.shape[-1])

    def _part_shape(self, key: str) -> tuple[int, ...]:
        return self.obs.images.get(key) or self.obs.vectors[key]

    # ---------------------------------------------------------------- heads

    def reward(self, feat: torch.Tensor) -> torch.Tensor:
        """Mean predicted reward ``(...)`` of features ``(..., F)``."""
        return self.twohot.mean(self.reward_head(feat))

    def cont(self, feat: torch.Tensor, mode: bool = False) -> torch.Tensor:
        """Continue probability (1 = the episode goes on) ``(...)`` of features ``(..., F)``;
        with ``mode``, its mode (0 or 1), as DreamerV3 uses it."""
        logits = self.cont_head(feat).squeeze(-1).float()
        return (logits > 0).float() if mode else torch.sigmoid(logits)

    # ----------------------------------------------------------------- loss

    def loss(self, batch: dict[str, torch.Tensor], state: State | None = None):
        """Per-term world-model losses averaged over ``(B, T)``.

        Args:
            batch: observation keys ``(B, T, ...)``, ``action`` ``(B, T, A)`` (the action
                that led into step t), ``reward`` ``(B, T)``, ``is_first`` and
                ``is_terminal`` ``(B, T)`` bool.
            state: the RSSM state before step 0 (default: the initial state).

        Returns:
            losses: dict of scalar losses (``image``, ``vector``, ``reward``, ``cont``,
                ``dyn``, ``rep``), metrics: dict of floats tensors, post: posterior
                states ``(B, T, ...)``, embed: the observations' embeddings ``(B, T, E)``.
        """
        B, T = batch["is_first"].shape
        obs = {k: batch[k] for k in (*self.obs.images, *self.obs.vectors)}
        embed = self.encode(obs)  # (B, T, E)
        state = self.rssm.initial(B) if state is None else state
        post, prior = self.rssm.observe(embed, batch["action"], batch["is_first"], state)
        dyn, rep, kl = self.rssm.kl_loss(post, prior, self.cfg.free_nats)
        feat = self.rssm.feature(post)  # (B, T, F)
        flat = rearrange(feat, "b t f -> (b t) f")
        losses = {"dyn": dyn.mean(), "rep": rep.mean()}
        if self.obs.images:
            pred = self.image_decoder(flat).float()  # (BT, C, H, W)
            target = (
                self._images(
                    {k: rearrange(obs[k], "b t h w c -> (b t) h w c") for k in self.obs.images}
                )
                / 255.0
                - 0.5
            )
            losses["image"] = (pred - target).square().sum((1, 2, 3)).mean()
        if self.obs.vectors:
            pred = self.vector_decoder(flat).float()  # (BT, d)
            target = symlog(self._vectors({k: obs[k].flatten(0, 1) for k in self.obs.vectors}))
            losses["vector"] = (pred - target).square().sum(-1).mean()
        losses["reward"] = self.twohot.nll(self.reward_head(feat), batch["reward"]).mean()
        cont_target = 1.0 - batch["is_terminal"].float()
        cont_logits = self.cont_head(feat).squeeze(-1).float()
        losses["cont"] = F.binary_cross_entropy_with_logits(cont_logits, cont_target)
        if self.cfg.prior_heads:
            # Imagination reads reward and continue off prior states: train the heads (and,
            # through them, the prior) on the prior features of the same steps too.
            prior_feat = self.rssm.feature(prior)  # (B, T, F)
            losses["reward_prior"] = self.twohot.nll(
                self.reward_head(prior_feat), batch["reward"]
            ).mean()
            prior_cont = self.cont_head(prior_feat).squeeze(-1).float()
            losses["cont_prior"] = F.binary_cross_entropy_with_logits(prior_cont, cont_target)
        metrics = {"kl": kl.mean(), "post_entropy": _entropy(post["logits"], self.cfg.unimix)}
        return losses, metrics, post, embed


def _entropy(logits: torch.Tensor, unimix: float) -> torch.Tensor:
    """Mean entropy of the latent distributions, summed over groups."""
    probs = unimix_probs(logits.detach(), unimix)
    return -(probs * probs.log()).sum((-2, -1)).mean()
