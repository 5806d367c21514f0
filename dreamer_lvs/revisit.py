"""Revisit detection: deciding "same state" from the world model's latent states.

LVS splits returns at the last visit of a state, so it needs to know when a trajectory
comes back to a state it has been in. In imagination there is no simulator, so the
decision is made on the RSSM's stochastic latent (``lvs.revisit``):

- ``code``: the discrete code (argmax class of each of the S groups) of the state's
  logits; two states are the same when at most ``lvs.threshold`` of the groups differ
  (0: exact code match).
- ``distance``: the mean total-variation distance between the two states' per-group
  class distributions (0 identical, 1 disjoint) is at most ``lvs.threshold``.
- ``embed``: the cosine distance between the encoder's embeddings of the two
  observations (the posterior's input) is at most ``lvs.threshold``. The embedding
  depends on the frame alone, not on the history the RSSM state carries, so a state seen
  again after a loop looks the same again; it exists on real (replayed or evaluation)
  steps only.
- ``oracle``: the world's ``info["revisit_key"]`` (simulator positions, as the paper did);
  available on real (replayed or evaluation) episodes only.
- ``off``: never the same (every step is a last visit: LVS becomes a plain Q critic).

Shape legend: L trajectory length, N trajectories, S groups, K classes, E embedding.
"""

from __future__ import annotations

import hashlib
from collections.abc import Hashable
from dataclasses import dataclass

import numpy as np
import torch

from dreamer_lvs.networks import unimix_probs

MODES = ("code", "distance", "embed", "oracle", "off")
LATENT_MODES = ("code", "distance", "embed")  # decided by the world model
DISTANCE_CHUNK = 2**24  # elements of one chunk of the ``distance`` comparison


def key_id(key: Hashable) -> int:
    """A stable int64 id of a hashable revisit key (the same in every process)."""
    digest = hashlib.blake2b(repr(key).encode(), digest_size=8).digest()
    return int.from_bytes(digest, "little", signed=True)


def same_state(
    logits: torch.Tensor | None,
    mode: str,
    threshold: float = 0.0,
    keys: torch.Tensor | None = None,
    unimix: float = 0.01,
    embed: torch.Tensor | None = None,
) -> torch.Tensor:
    """Pairwise "same state" decisions along trajectories.

    Args:
        logits: ``(L, N, S, K)`` latent logits of the states (``code``, ``distance``).
        mode: one of :data:`MODES`.
        threshold: largest fraction of differing groups (``code``), largest mean
            total-variation distance (``distance``) or largest cosine distance
            (``embed``) still called the same state.
        keys: ``(L, N)`` int64 oracle key ids (``oracle``).
        unimix: the RSSM's uniform mix (``distance`` compares the mixed distributions).
        embed: ``(L, N, E)`` encoder embeddings of the observations (``embed``).

    Returns:
        ``(L, L, N)`` bool, ``[t, i]`` True when state i is judged the same as state t
        (symmetric, True on the diagonal except for ``off``).
    """
    if mode == "oracle":
        if keys is None:
            raise ValueError("revisit mode 'oracle' needs the world's revisit keys")
        return keys[:, None] == keys[None, :]  # (L, L, N)
    if mode == "embed":
        if embed is None:
            raise ValueError("revisit mode 'embed' needs the observations' embeddings")
        unit = torch.nn.functional.normalize(embed.float(), dim=-1).transpose(0, 1)  # (N, L, E)
        cosine = (unit @ unit.transpose(1, 2)).permute(1, 2, 0)  # (L, L, N)
        return 1.0 - cosine <= threshold + 1e-6
    if logits is None:
        raise ValueError(f"revisit mode '{mode}' needs latent logits")
    L, N = logits.shape[:2]
    if mode == "off":
        return torch.zeros(L, L, N, dtype=torch.bool, device=logits.device)
    if mode == "code":
        code = logits.argmax(-1)  # (L, N, S)
        differ = (code[:, None] != code[None, :]).float().mean(-1)  # (L, L, N)
        return differ <= threshold + 1e-6
    if mode == "distance":
        probs = unimix_probs(logits.float(), unimix)  # (L, N, S, K)
        out = torch.empty(L, L, N, dtype=torch.bool, device=logits.device)
        # Rows of the pairwise (rows, L, N, S, K) difference at a time: at most about
        # DISTANCE_CHUNK elements (a whole (L, L, N, S, K) tensor is ~1 GB at xs sizes).
        rows = max(1, DISTANCE_CHUNK // max(1, probs[0].numel() * L))
        for i in range(0, L, rows):
            diff = probs[i : i + rows, None] - probs[None, :]  # (rows, L, N, S, K)
            tv = 0.5 * diff.abs().sum(-1).mean(-1)  # (rows, L, N)
            out[i : i + rows] = tv <= threshold + 1e-6
        return out
    raise ValueError(f"unknown revisit mode '{mode}' (known: {', '.join(MODES)})")


@dataclass
class PairCounts:
    """Pair counts of a detector against the oracle over episodes (pairs i < j)."""

    true_positive: int = 0
    predicted: int = 0
    actual: int = 0

    def add(self, predicted: np.ndarray, actual: np.ndarray) -> None:
        """Fold in one episode's ``(L, L)`` bool matrices (upper triangle used)."""
        upper = np.triu(np.ones(predicted.shape, dtype=bool), k=1)
        p, a = predicted & upper, actual & upper
        self.true_positive += int((p & a).sum())
        self.predicted += int(p.sum())
        self.actual += int(a.sum())

    @property
    def precision(self) -> float | None:
        return self.true_positive / self.predicted if self.predicted else None

    @property
    def recall(self) -> float | None:
        return self.true_positive / self.actual if self.actual else None
