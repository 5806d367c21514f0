"""Replay: a step stream kept in memory and persisted to the run folder in chunks.

Steps are appended one at a time (one environment stream). Every ``chunk`` steps the
pending steps are written to ``replay/chunk-{index:06d}.npz`` (zip-compressed; the stored
chunks of earlier versions load the same) atomically (temp file and rename), so a killed
run loses at most the chunk in progress. :meth:`Replay.flush` writes a partial chunk
(called at checkpoints), and :meth:`Replay.load` reads the chunks back (up to a step
count, for resuming from a checkpoint).

Sampling draws fixed-length windows of ``length`` consecutive steps uniformly from the
last ``capacity`` steps, with the replay's own seeded generator; windows may span episode
boundaries, where ``is_first`` resets the model state (as in DreamerV3). Optionally a
fraction ``recent`` of each batch is drawn from the newest ``recent_steps`` steps only
(the recency share of DreamerV3's later replay mixtures), so that on-policy targets from
real windows follow the current policy.

A step is a dict of arrays: observation keys, ``action`` (the action that led into this
step; zeros at an episode start), ``reward`` (received on arriving here), ``is_first``,
``is_last``, ``is_terminal``.
"""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np

from dreamer_lvs.io import atomic_write_bytes

CHUNK_RE = re.compile(r"chunk-(\d{6})\.npz$")


class Replay:
    """Uniform sequence replay with chunked persistence.

    Args:
        capacity: most recent steps kept for sampling.
        length: T, the sequence length of a sample.
        seed: seed of the sampling generator.
        directory: folder for chunk files, or None to keep nothing on disk.
        chunk: steps per chunk file.
        recent: fraction of each batch drawn from the newest ``recent_steps`` steps.
        recent_steps: size of that recent window (at least ``length`` steps are used).
    """

    def __init__(
        self,
        capacity: int,
        length: int,
        seed: int | np.random.Generator,
        directory: str | Path | None = None,
        chunk: int = 1024,
        recent: float = 0.0,
        recent_steps: int = 0,
    ):
        if capacity < length:
            raise ValueError(f"replay capacity {capacity} is smaller than the length {length}")
        if not 0.0 <= recent <= 1.0:
            raise ValueError(f"replay recent fraction {recent} is outside [0, 1]")
        self.capacity, self.length, self.chunk = capacity, length, chunk
        self.recent, self.recent_steps = recent, recent_steps
        self.rng = np.random.default_rng(seed)
        self.directory = Path(directory) if directory is not None else None
        self.data: dict[str, np.ndarray] = {}
        self.steps = 0  # steps ever added (the stream position)
        self.pending: list[dict[str, np.ndarray]] = []
        self.chunks_written = 0

    def __len__(self) -> int:
        """Steps available for sampling."""
        return min(self.steps, self.capacity)

    # ----------------------------------------------------------------- adding

    def _allocate(self, step: dict[str, np.ndarray]) -> None:
        self.data = {
            k: np.zeros((self.capacity, *np.shape(v)), np.asarray(v).dtype) for k, v in step.items()
        }

    def add(self, step: dict[str, np.ndarray]) -> None:
        """Append one step; writes a chunk file when ``chunk`` steps are pending."""
        self._store(step)
        if self.directory is not None:
            self.pending.append(step)
            if len(self.pending) >= self.chunk:
                self.flush()

    def _store(self, step: dict[str, np.ndarray]) -> None:
        if not self.data:
            self._allocate(step)
        if set(step) != set(self.data):
            keys, have = sorted(step), sorted(self.data)
            raise ValueError(f"step keys {keys} differ from replay keys {have}")
        i = self.steps % self.capacity
        for k, v in step.items():
            self.data[k][i] = v
        self.steps += 1

    def flush(self) -> None:
        """Write the pending steps (if any) as one chunk file."""
        if not self.pending or self.directory is None:
            return
        arrays = {k: np.stack([s[k] for s in self.pending]) for k in self.pending[0]}
        buffer = io.BytesIO()
        np.savez_compressed(buffer, **arrays)  # Cliff 32 x 32 frames: 3.2 MB -> 39 KB a chunk
        path = self.directory / f"chunk-{self.chunks_written:06d}.npz"
        atomic_write_bytes(path, buffer.getvalue())
        self.chunks_written += 1
        self.pending = []

    # ---------------------------------------------------------------- loading

    @staticmethod
    def chunk_files(directory: str | Path) -> list[Path]:
        """Chunk files of a folder in write order."""
        files = [p for p in Path(directory).glob("chunk-*.npz") if CHUNK_RE.search(p.name)]
        return sorted(files, key=lambda p: int(CHUNK_RE.search(p.name).group(1)))

    def load(self, limit: int | None = None) -> int:
        """Read this replay's chunk files back into memory, in order.

        Args:
            limit: read no more than this many steps (the step count of a checkpoint);
                chunk files past it are renamed ``*.npz.after-checkpoint`` and left alone.

        Returns:
            The number of steps loaded.
        """
        if self.directory is None:
            return 0
        for path in self.chunk_files(self.directory):
            if limit is not None and self.steps >= limit:
                path.rename(path.with_name(path.name + ".after-checkpoint"))
                continue
            try:
                with np.load(path) as npz:
                    arrays = {k: npz[k] for k in npz.files}
            except (OSError, ValueError) as exc:
                raise ValueError(f"cannot read replay chunk '{path}': {exc}") from None
            n = len(next(iter(arrays.values())))
            if limit is not None:
                n = min(n, limit - self.steps)
            for t in range(n):
                self._store({k: v[t] for k, v in arrays.items()})
            self.chunks_written = int(CHUNK_RE.search(path.name).group(1)) + 1
        return self.steps

    # --------------------------------------------------------------- sampling

    def sample(self, batch: int) -> dict[str, np.ndarray]:
        """``batch`` windows of ``length`` consecutive steps: dict of ``(B, T, ...)``.

        The first step of every window is marked ``is_first`` (the model starts fresh).
        """
        size = len(self)
        if size < self.length:
            raise ValueError(f"replay holds {size} steps, fewer than the length {self.length}")
        oldest = self.steps - size  # stream position of the oldest kept step
        starts = oldest + self.rng.integers(0, size - self.length + 1, batch)  # (B,)
        fresh = int(round(batch * self.recent)) if self.recent_steps else 0
        if fresh:  # the last `fresh` windows start inside the newest recent_steps steps
            window = min(size, max(self.recent_steps, self.length))
            newest = self.steps - window
            starts[batch - fresh :] = newest + self.rng.integers(0, window - self.length + 1, fresh)
        index = (starts[:, None] + np.arange(self.length)[None]) % self.capacity  # (B, T)
        out = {k: v[index] for k, v in self.data.items()}
        out["is_first"] = out["is_first"].copy()
        out["is_first"][:, 0] = True
        return out
