"""The random policy of the prefill: uniform actions, each held for a geometric number of
steps.

DreamerV3 fills its replay with a new uniform action every step (``hold`` 1). Where the
first reward lies at the end of a long straight walk, as ViZDoom's target pad does, such a
policy jitters in place and never finds it; holding each action for a geometric number of
steps of mean ``hold`` walks on (``scripts/prefill_reach.py`` measures how often each
``hold`` reaches a world's reward).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np


class HeldRandomActions:
    """Uniformly random actions of ``space``, each repeated for ``Geometric(1 / hold)``
    steps (mean ``hold``); :meth:`reset` ends the current hold (at an episode start).

    With ``hold`` 1 it draws exactly one uniform action per call from ``rng``, the same
    stream as a plain uniform policy."""

    def __init__(self, space: gym.Space, rng: np.random.Generator, hold: float = 1.0):
        if hold < 1:
            raise ValueError(f"hold must be >= 1, got {hold}")
        self.space, self.rng, self.hold = space, rng, float(hold)
        self.action = None
        self.left = 0

    def reset(self) -> None:
        """End the current hold: the next call draws a new action."""
        self.left = 0

    def __call__(self):
        if self.left <= 0:
            space = self.space
            if isinstance(space, gym.spaces.Discrete):
                self.action = int(space.start + self.rng.integers(space.n))
            else:
                self.action = self.rng.uniform(space.low, space.high).astype(np.float32)
            self.left = int(self.rng.geometric(1.0 / self.hold)) if self.hold > 1 else 1
        self.left -= 1
        return self.action
