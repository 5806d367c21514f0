"""Helpers shared by the tests."""

import importlib.util
from pathlib import Path

SCRIPTS = Path(__file__).resolve().parent.parent / "scripts"

# Training flags of a run that finishes in seconds (tiny model, 16 px, early evaluations).
TINY = [
    "--size",
    "tiny",
    "--quiet",
    "--set",
    "env.image_size=16",
    "--set",
    "train.prefill=40",
    "--set",
    "train.eval_every=60",
    "--set",
    "train.log_every=20",
]


def rollout(env, actions, seed):
    """Play ``actions`` (resetting whenever an episode ends); return every step's data."""
    obs, info = env.reset(seed=seed)
    trace = [(obs.copy(), info)]
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(int(action))
        trace.append((obs.copy(), reward, terminated, truncated, info))
        if terminated or truncated:
            obs, info = env.reset()
            trace.append((obs.copy(), info))
    return trace


def load_script(name: str):
    """The module of ``scripts/{name}.py`` (scripts are not an installed package)."""
    spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
