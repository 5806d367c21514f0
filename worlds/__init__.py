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
    WorldSpec(
        "worlds/DoomNavigation-v0",
        "doom",
        "worlds.doom:DoomNavigation",
        300,
        1.0,
        "ViZDoom: reach the green pad; short red corridor with shooting guards, safe detour",
    ),
    WorldSpec(
        "worlds/JacoGrasp-v0",
        "jaco",
        "worlds.jaco:JacoGrasp",
        100,
        1.0,
        "grasp the red cube past the gray wall; random moves on the straight line (p=0.4)",
    ),
    WorldSpec(
        "worlds/YoubotCover-v0",
        "youbot",
        "worlds.youbot:YoubotCover",
        200,
        6.0,
        "cover the room's six floor cells with a youBot-like base; -0.1 per wall hit",
    ),
)


def register() -> None:
    """Register every world with Gymnasium (once; ids and entry points only, so no world
    module is imported). Runs on ``import worlds``, and, through the ``gymnasium.envs``
    plugin of the install, whenever ``gymnasium`` is imported (``dreamer_lvs.gym_plugin``)."""
    for world in WORLDS:
        if world.id not in gym.registry:
            gym.register(
                id=world.id, entry_point=world.entry_point, max_episode_steps=world.horizon
            )


register()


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
