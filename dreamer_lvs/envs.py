"""Environment construction from the ``env`` config section."""

from __future__ import annotations

import gymnasium as gym

import worlds


def make_env(cfg, obs: str | None = None) -> gym.Env:
    """The configured world; ``obs`` overrides ``cfg.env.obs`` (tabular agents use vectors).

    Grid-world options (layout, slip probability) are passed to grid worlds only.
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
    return worlds.make(env_cfg.name, **kwargs)
