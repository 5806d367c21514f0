"""Time to result: the wall time until a greedy policy solves a world, confirmed.

Each seed trains from scratch with the world's preset (``configs/world/{world}.yaml``) in
a process of its own. At the preset's evaluation cadence the trainer runs a greedy
evaluation of :data:`EVAL_EPISODES` episodes; when one reaches the threshold, a
:data:`CONFIRM_EPISODES`-episode greedy evaluation on episodes of their own confirms it.
The run stops at the first confirmation or at the time limit; a failed confirmation
does not stop training (``train.solve_at``, in the trainer). The wall time is measured
by the parent from the start of the seed's process to its end, so it counts everything:
start-up, prefill, updates, evaluations, confirmations and recordings.

The default thresholds are the paper's Table IV LVS values less 5%.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import platform
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

THRESHOLDS = {"cliff": 0.95, "gathering": 2.85, "doom": 0.95, "jaco": 0.94, "youbot": 5.7}
EVAL_EPISODES = 20
CONFIRM_EPISODES = 100
KILL_GRACE_S = 300.0  # a seed still running this long past its limit is terminated
VECTOR_FLAGS = ("avx2", "avx512f", "avx512_bf16", "amx_tile", "amx_bf16", "neon", "sve")
RESULT_KEYS = (
    "env",
    "method",
    "seed",
    "solved",
    "wall_s",
    "env_steps",
    "updates",
    "threshold",
    "confirm_mean",
    "cpu",
    "device",
    "precision",
)


def cpu_description() -> str:
    """The processor's model name and vector extensions, e.g. ``AMD EPYC (avx2 avx512f)``,
    and the number of cores this process may use."""
    name, flags = platform.processor() or platform.machine(), set()
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        text = ""
    for line in text.splitlines():
        key, _, value = line.partition(":")
        key = key.strip().lower()
        if key == "model name" and value.strip():
            name = value.strip()
        elif key in ("flags", "features") and not flags:
            flags = set(value.split())
    found = " ".join(f for f in VECTOR_FLAGS if f in flags) or "no listed vector extensions"
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return f"{name} ({found}; {cores} cores)"


def device_description(device) -> str:
    """``cpu``, or the CUDA device's name."""
    if device.type == "cuda":
        import torch

        return f"{device} ({torch.cuda.get_device_name(device)})"
    return str(device)


@dataclass(frozen=True)
class Job:
    """One seed of a time-to-result benchmark."""

    env: str
    method: str
    seed: int
    threshold: float
    limit_s: float
    overrides: tuple[str, ...] = ()
    logdir: str | None = None  # run folders go here; None: a temporary folder, removed


def train_seed(job: Job, started: float) -> dict[str, Any]:
    """Train one seed until confirmed or the limit; the result without ``wall_s``."""
    from dreamer_lvs.config import load_config, save_config, train_presets
    from dreamer_lvs.io import make_run_dir
    from dreamer_lvs.trainer import Trainer

    cfg = load_config(
        train_presets(job.env),
        [
            "env.obs=pixels",
            f"train.eval_episodes={EVAL_EPISODES}",
            f"train.confirm_episodes={CONFIRM_EPISODES}",
            *job.overrides,
            f"train.solve_at={job.threshold}",
            f"env.name={job.env}",
            f"train.method={job.method}",
            f"seed={job.seed}",
        ],
    )
    with tempfile.TemporaryDirectory(prefix="dreamer-lvs-bench-") as tmp:
        run_dir = make_run_dir(job.logdir or tmp, job.env, job.method, job.seed)
        save_config(cfg, run_dir / "config.yaml")
        deadline = started + job.limit_s
        trainer = Trainer(cfg, run_dir, progress=False, deadline=deadline)
        results = trainer.run()
        keys = ("env_step", "update", "final", "mean_return", "confirm_mean", "wall_s", "eval_s")
        evals = [{k: e[k] for k in keys if k in e} for e in _read_evals(run_dir)]
    confirmations = results["confirmations"]
    return {
        "env": job.env,
        "method": job.method,
        "seed": job.seed,
        "solved": bool(results["solved"]),
        "env_steps": results["env_steps"],
        "updates": results["updates"],
        "threshold": job.threshold,
        "confirm_mean": confirmations[-1]["confirm_mean"] if confirmations else None,
        "cpu": cpu_description(),
        "device": device_description(trainer.device),
        "precision": "bf16" if trainer.agent.bf16 else "fp32",
        "limit_s": job.limit_s,
        "steps_budget": cfg.train.steps,
        "stopped_by": "confirmation" if results["solved"] else _stop_reason(results, cfg, deadline),
        "confirmations": confirmations,
        "evals": evals,
        "run_dir": str(run_dir) if job.logdir else None,
    }


def _stop_reason(results: dict[str, Any], cfg, deadline: float) -> str:
    if results["env_steps"] >= cfg.train.steps:
        return "steps"
    return "limit" if time.perf_counter() >= deadline else "interrupted"


def _read_evals(run_dir: Path) -> list[dict[str, Any]]:
    path = run_dir / "evals.jsonl"
    if not path.is_file():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def _child(job: Job, threads: int, started: float, out: str) -> None:
    """Entry point of a seed's process: writes its result (or error) as JSON to ``out``."""
    import torch

    from dreamer_lvs.io import atomic_write_json

    if threads:
        torch.set_num_threads(threads)
    try:
        result = train_seed(job, started)
    except Exception as exc:  # reported by the parent as a failed seed, in one line
        result = {"error": f"{type(exc).__name__}: {exc}".splitlines()[0]}
    atomic_write_json(out, result)


def run(jobs: list[Job], workers: int = 1, threads: int = 0, on_done=None) -> list[dict]:
    """Run every job in its own spawned process, ``workers`` at a time.

    ``threads`` sets each process's torch threads (0: torch's default). ``on_done`` is
    called with each result as it arrives. Returns the results in job order; a seed whose
    process failed has ``solved`` False and an ``error``.
    """
    ctx = mp.get_context("spawn")
    results: dict[int, dict[str, Any]] = {}
    running: dict[int, tuple[Any, float, str]] = {}
    pending = list(enumerate(jobs))
    with tempfile.TemporaryDirectory(prefix="dreamer-lvs-to-result-") as tmp:
        try:
            while pending or running:
                while pending and len(running) < max(1, workers):
                    index, job = pending.pop(0)
                    out = os.path.join(tmp, f"{index}.json")
                    began = time.perf_counter()
                    # The child's deadline counts from here: its start-up is in the limit.
                    proc = ctx.Process(
                        target=_child, args=(job, threads, time.perf_counter(), out), daemon=True
                    )
                    proc.start()
                    running[index] = (proc, began, out)
                time.sleep(0.2)
                for index, (proc, began, out) in list(running.items()):
                    if proc.is_alive():
                        if time.perf_counter() - began > jobs[index].limit_s + KILL_GRACE_S:
                            proc.terminate()  # stuck past its own deadline
                        continue
                    proc.join()
                    wall = time.perf_counter() - began
                    del running[index]
                    results[index] = _collect(jobs[index], out, wall, proc.exitcode)
                    if on_done is not None:
                        on_done(results[index])
        finally:
            for proc, _, _ in running.values():
                proc.terminate()
                proc.join()
    return [results[i] for i in range(len(jobs))]


def _collect(job: Job, out: str, wall: float, exitcode: int | None) -> dict[str, Any]:
    try:
        data = json.loads(Path(out).read_text())
    except (OSError, ValueError):
        data = {"error": f"the seed's process ended with exit code {exitcode} and no result"}
    if "error" in data:
        data = {
            "env": job.env,
            "method": job.method,
            "seed": job.seed,
            "solved": False,
            "threshold": job.threshold,
            **data,
        }
    data["wall_s"] = wall
    return data


def summary(results: list[dict[str, Any]]) -> dict[str, Any]:
    """Seeds solved and the median wall time over all seeds (an unsolved seed counts as
    never solved: the median is None when half or more are unsolved)."""
    walls = sorted(r["wall_s"] if r.get("solved") else float("inf") for r in results)
    median = float(np.median(walls)) if walls else None
    return {
        "seeds": len(results),
        "solved": sum(bool(r.get("solved")) for r in results),
        "median_wall_s": median if median is not None and np.isfinite(median) else None,
    }


def table(results: list[dict[str, Any]]) -> str:
    """A Markdown table of the results, one row per seed, then the summary line."""
    lines = [
        "| world | method | seed | solved | wall (s) | env steps | updates | threshold "
        "| confirmed mean | stopped by |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        confirm = r.get("confirm_mean")
        lines.append(
            f"| {r['env']} | {r['method']} | {r['seed']} | {'yes' if r.get('solved') else 'no'} "
            f"| {r['wall_s']:.0f} | {r.get('env_steps', '-')} | {r.get('updates', '-')} "
            f"| {r['threshold']:g} | {'-' if confirm is None else f'{confirm:.3f}'} "
            f"| {r.get('stopped_by', r.get('error', '-'))} |"
        )
    s = summary(results)
    median = "-" if s["median_wall_s"] is None else f"{s['median_wall_s']:.0f} s"
    cpu = next((r["cpu"] for r in results if "cpu" in r), cpu_description())
    lines.append("")
    lines.append(f"{s['solved']}/{s['seeds']} solved, median wall {median}; cpu: {cpu}")
    return "\n".join(lines)
