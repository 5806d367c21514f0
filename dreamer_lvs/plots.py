"""Learning-curve figures from run folders (greedy evaluations vs environment steps)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from dreamer_lvs.logger import read_jsonl


def eval_curve(run_dir: str | Path, key: str = "success_rate") -> tuple[np.ndarray, np.ndarray]:
    """``(env_steps, values)`` of a run's greedy evaluations (``success_rate`` or
    ``mean_return``)."""
    evals = [e for e in read_jsonl(Path(run_dir) / "evals.jsonl") if e.get(key) is not None]
    return np.array([e["env_step"] for e in evals]), np.array([e[key] for e in evals])


def plot_curves(
    runs: Sequence[tuple[str, str | Path]],
    path: str | Path,
    key: str = "success_rate",
    title: str = "",
) -> Path:
    """One line per ``(label, run_dir)``; writes a PNG (headless Agg backend)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 3.6), dpi=110)
    for label, run_dir in runs:
        steps, values = eval_curve(run_dir, key)
        ax.plot(steps, values, marker="o", markersize=3, label=label)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("greedy " + key.replace("_", " "))
    if title:
        ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
