"""Benchmarks behind ``dreamer-lvs bench`` and ``dreamer-lvs envs --check``.

- The Dreamer update and loop, per size preset (:func:`run`): for each size, in a fresh
  process (so peak memory is its own), a short real training run (random prefill, then the
  actor with ``train_ratio`` updates per step) on a pixel world; the median time of one
  gradient update, the environment steps per second of the loop after prefill, the peak
  resident memory, the FLOPs of one update (``torch.utils.flop_counter``) and the fraction
  of this machine's matrix-product peak they achieve in the precision used.
- The worlds (:func:`check`, :func:`step_render_speed`): every world exposes
  ``scripted_action()`` on its unwrapped env, a privileged policy (the exact optimal policy
  for grid worlds, waypoint or tour policies for the simulator worlds); its return over
  seeds and the speed of step + render at 64 x 64 pixels.
"""

from __future__ import annotations

import multiprocessing as mp
import resource
import statistics
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch
from torch.utils.flop_counter import FlopCounterMode

import worlds
from dreamer_lvs.config import load_config, train_presets
from dreamer_lvs.trainer import Trainer, to_tensors

# ------------------------------------------------------------ the Dreamer update


def matmul_peak(dtype: torch.dtype, device: torch.device, size: int = 2048, seconds=1.0) -> float:
    """Measured FLOP/s of square matrix products in ``dtype`` on ``device``."""
    a = torch.randn(size, size, device=device, dtype=dtype)
    b = torch.randn(size, size, device=device, dtype=dtype)
    a @ b  # warm-up
    _sync(device)
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        a @ b
        n += 1
    _sync(device)
    return 2 * size**3 * n / (time.perf_counter() - start)


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def bench_size(
    size: str, device: str, overrides: list[str], updates: int, env: str = "cliff"
) -> dict[str, Any]:
    """Benchmark one size preset in this process; see the module docstring."""
    base = load_config(train_presets(env, size), [f"env.name={env}"])
    per_step = base.train.train_ratio / (base.train.batch * base.train.length)
    prefill = max(base.train.length + 8, 128)
    steps = prefill + max(1, round(updates / per_step))
    cfg = load_config(
        train_presets(env, size),
        [
            f"env.name={env}",
            "env.obs=pixels",
            f"train.device={device}",
            f"train.prefill={prefill}",
            f"train.steps={steps}",
            "train.eval_episodes=0",
            f"train.checkpoint_every={10**9}",
            *overrides,
        ],
    )
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(cfg, Path(tmp), progress=False)
        agent = trainer.agent
        times: list[float] = []
        step_at_first_update: list[tuple[int, float]] = []
        train_step = agent.train_step

        def timed(batch):
            if not step_at_first_update:
                step_at_first_update.append((trainer.counters.env_steps, time.perf_counter()))
            _sync(agent.device)
            start = time.perf_counter()
            out = train_step(batch)
            _sync(agent.device)
            times.append(time.perf_counter() - start)
            return out

        agent.train_step = timed
        trainer.run()
        loop_end = time.perf_counter()
        first_step, first_time = step_at_first_update[0]
        env_steps_per_s = (trainer.counters.env_steps - first_step) / (loop_end - first_time)
        # FLOPs of one update, counted on a fresh replay sample.
        batch = to_tensors(trainer.replay.sample(cfg.train.batch), agent.device)
        with FlopCounterMode(display=False) as counter:
            train_step(batch)
        flops = counter.get_total_flops()
    dev = agent.device
    bf16 = agent.bf16
    peak = matmul_peak(torch.bfloat16 if bf16 else torch.float32, dev)
    median = statistics.median(times[1:] if len(times) > 2 else times)
    if dev.type == "cuda":
        peak_mb = torch.cuda.max_memory_allocated(dev) / 2**20
    else:
        peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {
        "size": size,
        "device": str(dev),
        "precision": "bf16" if bf16 else "fp32",
        "updates_per_s": 1.0 / median,
        "s_per_update": median,
        "env_steps_per_s": env_steps_per_s,
        "peak_rss_mb": peak_mb,
        "flops_per_update": flops,
        "peak_flops": peak,
        "peak_fraction": flops / median / peak,
        "parameters": agent.parameter_counts()["total"],
        "updates_timed": len(times),
        "batch": [cfg.train.batch, cfg.train.length],
        "image_size": cfg.env.image_size,
    }


def _worker(args) -> dict[str, Any]:
    torch.set_num_threads(args[-1]) if args[-1] else None
    return bench_size(*args[:-1])


def run(
    sizes: list[str], device: str, overrides: list[str], updates: int, threads: int = 0
) -> list[dict[str, Any]]:
    """Benchmark each size in its own spawned process (clean peak memory)."""
    ctx = mp.get_context("spawn")
    out = []
    for size in sizes:
        # A process pool executor (not multiprocessing.Pool) fails loudly when its worker
        # dies (e.g. out of memory) instead of waiting forever.
        with ProcessPoolExecutor(1, mp_context=ctx) as pool:
            job = (size, device, overrides, updates, "cliff", threads)
            out.append(pool.submit(_worker, job).result())
    return out


# ------------------------------------------------------------------ the worlds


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
