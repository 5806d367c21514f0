"""The paper's worlds as Gymnasium environments, registered in one place.

``worlds.make("cliff", obs="pixels")`` builds a world by short name or id.
"""

from __future__ import annotations

import importlib
import inspect
from dataclasses import dataclass

import gymnasium as gym

from worlds.maps import WorldMap, empty_map, to_pixels


@dataclass(frozen=True)
class WorldSpec:
    """One registered world."""

    id: str
    short: str
    entry_point: str
    horizon: int
    max_return: float
    description: str
    top_down_map: str | None = None  # "module:function" building its map (worlds.maps)


WORLDS: tuple[WorldSpec, ...] = (
    WorldSpec(
        "worlds/CliffWalking-v0",
        "cliff",
        "worlds.grid:CliffWalking",
        100,
        1.0,
        "reach the star, avoid the cliff; slip area (p=0.4)",
        "worlds.maps:grid_map",
    ),
    WorldSpec(
        "worlds/Gathering-v0",
        "gathering",
        "worlds.grid:Gathering",
        150,
        3.0,
        "collect the three green diamonds; dead and slip areas",
        "worlds.maps:grid_map",
    ),
    WorldSpec(
        "worlds/DoomNavigation-v0",
        "doom",
        "worlds.doom:DoomNavigation",
        300,
        1.0,
        "ViZDoom: reach the green pad; short red corridor with shooting guards, safe detour",
        "worlds.maps:doom_map",
    ),
    WorldSpec(
        "worlds/JacoGrasp-v0",
        "jaco",
        "worlds.jaco:JacoGrasp",
        100,
        1.0,
        "grasp the red cube past the gray wall; random moves on the straight line (p=0.4)",
        "worlds.maps:jaco_map",
    ),
    WorldSpec(
        "worlds/YoubotCover-v0",
        "youbot",
        "worlds.youbot:YoubotCover",
        200,
        6.0,
        "cover the room's six floor cells with a youBot-like base; -0.1 per wall hit",
        "worlds.maps:youbot_map",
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


def _spec_of(env: gym.Env) -> WorldSpec | None:
    """The registered world whose entry point built ``env`` (wrappers allowed)."""
    cls = type(env.unwrapped)
    entry = f"{cls.__module__}:{cls.__name__}"
    return next((w for w in WORLDS if w.entry_point == entry), None)


def _load(entry_point: str):
    module, _, name = entry_point.partition(":")
    return getattr(importlib.import_module(module), name)


def constructor_arguments(name: str) -> frozenset[str]:
    """The keyword arguments of the constructor of the world ``name`` (short name or id)."""
    return frozenset(inspect.signature(_load(spec(name).entry_point)).parameters)


def top_down_map(env: gym.Env) -> WorldMap:
    """The top-down map of a registered world's env (wrappers allowed), in the pixel
    coordinates of its raster; a map of positions only for an env no world supplies."""
    world = _spec_of(env)
    if world is None or world.top_down_map is None:
        return empty_map()
    return to_pixels(_load(world.top_down_map)(env))


def action_names(env: gym.Env) -> list[str]:
    """Names of a discrete world's actions (its module's ``ACTIONS``), else the indices."""
    n = int(getattr(env.action_space, "n", 1) or 1)
    names = getattr(importlib.import_module(type(env.unwrapped).__module__), "ACTIONS", None)
    return list(names) if names is not None and len(names) == n else [str(i) for i in range(n)]
