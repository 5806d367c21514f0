"""Independent random streams of one run, derived from its seed.

Every consumer of randomness in a run (training episode resets, evaluation episodes,
confirmation episodes, the final evaluation, replay sampling, the prefill policy) draws
from its own stream,
``numpy.random.SeedSequence([run_seed, stream, index])``. Streams of two run seeds never
share a value by construction (``seed + k`` offsets would: run seed s + 1's first episode
would be run seed s's second), and evaluation seeds are a function of the run seed alone,
so two methods at one seed are scored on the same episodes (paired comparisons).
"""

from __future__ import annotations

import numpy as np

TRAIN_EPISODE, EVALUATION, CONFIRMATION, REPLAY, PREFILL, FINAL_EVALUATION = range(6)


def stream_seed(run_seed: int, stream: int, index: int = 0) -> int:
    """A 31-bit seed for item ``index`` of ``stream`` (one of the constants above)."""
    state = np.random.SeedSequence([int(run_seed) % 2**32, stream, int(index)]).generate_state(1)
    return int(state[0] >> 1)


def stream_rng(run_seed: int, stream: int) -> np.random.Generator:
    """A generator of its own for ``stream`` of run ``run_seed``."""
    return np.random.default_rng(np.random.SeedSequence([int(run_seed) % 2**32, stream]))
