"""Environment construction from the ``env`` config section, and time-awareness.

Time-awareness (TA; Pardo et al. 2018, the paper's baseline) puts the elapsed time into
the observation so that the time limit becomes an observable end: the fraction of the
horizon elapsed, ``t / horizon`` in [0, 1], is appended as an extra image channel to
pixel observations (:func:`time_channel`) and as an extra element to vector observations.
The trainer then records a timeout as a termination for ``ta``.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import worlds
from dreamer_lvs.config import WORLD_OPTIONS


def time_channel(height: int, width: int, fraction: float) -> np.ndarray:
    """``(H, W, 1)`` uint8 channel whose mean is ``255 * fraction`` to ``1 / (H W)``.

    A constant ``round(255 * fraction)`` has 256 levels, so with a horizon above 255 (Doom:
    300) neighbouring steps would look the same. Here the channel holds ``floor(v)``,
    ``v = 255 * fraction``, and its first ``round((v - floor(v)) H W)`` pixels in raster
    order one more: every step of a horizon up to ``255 H W`` gets its own channel.
    """
    value = 255.0 * min(max(fraction, 0.0), 1.0)
    base = int(np.floor(value))
    extra = round((value - base) * height * width)
    flat = np.full(height * width, base, np.uint8)
    flat[:extra] += 1
    return flat.reshape(height, width, 1)


class TimeAware(gym.ObservationWrapper):
    """Append the elapsed fraction of the horizon to every observation.

    Image observations ``(H, W, C)`` uint8 get a channel ``(H, W, C + 1)``; vector
    observations ``(d,)`` get an element ``(d + 1,)``. A ``Dict`` observation gets the
    time in each of its image parts and in a ``"time"`` vector part.

    Args:
        env: the environment (already under its ``TimeLimit``).
        horizon: the episode step limit.
    """

    def __init__(self, env: gym.Env, horizon: int):
        super().__init__(env)
        self.horizon, self.t = int(horizon), 0
        self.observation_space = self._space(env.observation_space)

    def _space(self, space: gym.Space) -> gym.Space:
        if isinstance(space, gym.spaces.Dict):
            parts = {k: self._space(v) if len(v.shape) == 3 else v for k, v in space.items()}
            parts["time"] = gym.spaces.Box(0.0, 1.0, (1,), np.float32)
            return gym.spaces.Dict(parts)
        if len(space.shape) == 3:
            h, w, c = space.shape
            return gym.spaces.Box(0, 255, (h, w, c + 1), np.uint8)
        low = np.append(space.low, 0.0).astype(np.float32)
        high = np.append(space.high, 1.0).astype(np.float32)
        return gym.spaces.Box(low, high, dtype=np.float32)

    def reset(self, **kwargs):
        self.t = 0
        return super().reset(**kwargs)

    def step(self, action):
        self.t += 1
        return super().step(action)

    @property
    def fraction(self) -> float:
        return min(self.t / self.horizon, 1.0)

    def observation(self, observation):
        return self.with_time(observation, self.fraction)

    def with_time(self, observation, fraction: float):
        """``observation`` with the elapsed fraction ``fraction`` appended."""
        if isinstance(observation, dict):
            out = {
                k: self.with_time(v, fraction) if np.ndim(v) == 3 else v
                for k, v in observation.items()
            }
            out["time"] = np.array([fraction], np.float32)
            return out
        observation = np.asarray(observation)
        if observation.ndim == 3:
            channel = time_channel(*observation.shape[:2], fraction)
            return np.concatenate([observation, channel], -1)
        return np.append(observation, np.float32(fraction)).astype(np.float32)


def make_env(cfg, obs: str | None = None) -> gym.Env:
    """The configured world; ``obs`` overrides ``cfg.env.obs`` (tabular agents use vectors).

    Grid-world options (layout, slip probability) are passed to grid worlds only; method
    ``ta`` wraps the world in :class:`TimeAware`.
    """
    env_cfg = cfg.env
    world = worlds.spec(env_cfg.name)
    kwargs = {"obs": obs or env_cfg.obs, "horizon": env_cfg.horizon}
    if kwargs["obs"] == "pixels":
        kwargs["image_size"] = env_cfg.image_size
    if world.entry_point.startswith("worlds.grid:"):
        kwargs["slip_prob"] = env_cfg.slip_prob
        if env_cfg.layout is not None:
            kwargs["layout"] = env_cfg.layout
    for key in WORLD_OPTIONS:
        if (value := getattr(env_cfg, key)) is not None:
            if key not in worlds.constructor_arguments(world.id):
                raise ValueError(f"env.{key} does not apply to the world '{world.short}'")
            kwargs[key] = value
    env = worlds.make(env_cfg.name, **kwargs)
    if getattr(getattr(cfg, "train", None), "method", None) == "ta":
        env = TimeAware(env, env_cfg.horizon or world.horizon)
    return env
