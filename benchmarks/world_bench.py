"""World checks: scripted solvability and step + render speed at 64x64 pixels.

Every world exposes ``scripted_action()`` on its unwrapped env: a privileged policy (the
exact optimal policy for grid worlds, waypoint or tour policies for the simulator worlds).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

import worlds


def scripted_returns(name: str, seeds: int = 10, obs: str = "vector") -> list[float]:
    """Return of the scripted policy on seeds ``0 .. seeds-1``."""
    env = worlds.make(name, obs=obs)
    out = []
    try:
        for seed in range(seeds):
            env.reset(seed=seed)
            total = 0.0
            while True:
                _, reward, terminated, truncated, _ = env.step(env.unwrapped.scripted_action())
                total += float(reward)
                if terminated or truncated:
                    break
            out.append(total)
    finally:
        env.close()
    return out


def step_render_speed(name: str, steps: int = 2000, image_size: int = 64) -> float:
    """Steps per second of ``step`` + ``render`` with pixel observations (scripted policy,
    resets included)."""
    env = worlds.make(name, obs="pixels", image_size=image_size)
    try:
        env.reset(seed=0)
        episode = 0
        start = time.perf_counter()
        for _ in range(steps):
            _, _, terminated, truncated, _ = env.step(env.unwrapped.scripted_action())
            env.render()
            if terminated or truncated:
                episode += 1
                env.reset(seed=episode)
        return steps / (time.perf_counter() - start)
    finally:
        env.close()


def save_frame(name: str, path: Path, image_size: int = 64) -> Path:
    """The first pixel observation of seed 0, upscaled 4x, as a PNG."""
    env = worlds.make(name, obs="pixels", image_size=image_size)
    try:
        obs, _ = env.reset(seed=0)
    finally:
        env.close()
    rgb = np.asarray(obs)[..., :3]
    big = cv2.resize(rgb, (4 * rgb.shape[1], 4 * rgb.shape[0]), interpolation=cv2.INTER_NEAREST)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), big[..., ::-1])
    return path


def check(names: list[str], frames_dir: Path, seeds: int = 10, steps: int = 2000) -> list[dict]:
    """One record per world: scripted return (mean over seeds), max return, speed, frame."""
    rows: list[dict[str, Any]] = []
    for name in names:
        spec = worlds.spec(name)
        returns = scripted_returns(name, seeds)
        rows.append(
            {
                "env": spec.short,
                "scripted_return": float(np.mean(returns)),
                "scripted_solved": int(sum(r >= spec.max_return - 1e-6 for r in returns)),
                "seeds": seeds,
                "max_return": spec.max_return,
                "steps_per_s": step_render_speed(name, steps),
                "frame": str(save_frame(name, frames_dir / f"{spec.short}.png")),
            }
        )
    return rows
