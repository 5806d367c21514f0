"""The paper's worlds as Gymnasium environments, registered in one place.

``worlds.make("cliff", obs="pixels")`` builds a world by short name or id.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym


@dataclass(frozen=True)
class WorldSpec:
    """One registered world."""

    id: str
    short: str
    entry_point: str
    horizon: int
    max_return: float
    description: str


WORLDS: tuple[WorldSpec, ...] = (
    WorldSpec(
        "worlds/CliffWalking-v0",
        "cliff",
        "worlds.grid:CliffWalking",
        100,
        1.0,
        "reach the star, avoid the cliff; slip area (p=0.4)",
    ),
    WorldSpec(
        "worlds/Gathering-v0",
        "gathering",
        "worlds.grid:Gathering",
        150,
        3.0,
        "collect the three green diamonds; dead and slip areas",
    ),
)

for _spec in WORLDS:
    if _spec.id not in gym.registry:
        gym.register(id=_spec.id, entry_point=_spec.entry_point, max_episode_steps=_spec.horizon)


def spec(name: str) -> WorldSpec:
    """The registered world with this short name or id.

    Raises:
        ValueError: unknown name, with the list of known ones.
    """
    for world in WORLDS:
        if name in (world.short, world.id, world.id.split("/")[-1]):
            return world
    known = ", ".join(w.short for w in WORLDS)
    raise ValueError(f"unknown world '{name}' (known: {known})")


def make(name: str, horizon: int | None = None, **kwargs) -> gym.Env:
    """``gymnasium.make`` by short name or id; ``horizon`` overrides ``max_episode_steps``."""
    world = spec(name)
    if horizon is not None and (not isinstance(horizon, int) or horizon <= 0):
        raise ValueError(f"horizon must be a positive integer, got {horizon!r}")
    return gym.make(world.id, max_episode_steps=horizon or world.horizon, **kwargs)
