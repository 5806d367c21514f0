"""Run folders: the files ``train``, ``tabular`` and ``compare`` write into them, and the
readers that ``compare`` (resume) and ``report`` (tables and figures) share.

A Dreamer run folder holds ``config.yaml``, ``results.json`` (final performance and
counters, the mean training return included), ``evals.jsonl`` (one line per greedy
evaluation), ``metrics.jsonl``, ``episodes.jsonl``, the replay and the checkpoint. A tabular
seed holds ``config.yaml``, ``results.json``, ``evals.jsonl`` and ``policies/*.png``. A run
made by ``compare`` also holds ``run.json`` (who it is and its state).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from dreamer_lvs import tabular
from dreamer_lvs.config import Config
from dreamer_lvs.io import atomic_write_bytes, atomic_write_text

# ----------------------------------------------------------------------- reading


def read_json(path: str | Path) -> dict[str, Any] | None:
    """A JSON object from ``path`` (None when missing, unreadable or not an object)."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def read_status(run_dir: str | Path) -> dict[str, Any]:
    """``run.json`` of a run folder ({} when there is none or it is unreadable)."""
    return read_json(Path(run_dir) / "run.json") or {}


def read_results(run_dir: str | Path) -> dict[str, Any] | None:
    """``results.json`` of a run folder (None when there is none or it is unreadable)."""
    return read_json(Path(run_dir) / "results.json")


def expected_runs(out: str | Path) -> list[dict[str, Any]]:
    """The job identities ``compare`` has queued into ``out`` (from ``compare.json``)."""
    data = read_json(Path(out) / "compare.json") or {}
    return [r for r in data.get("jobs", []) if isinstance(r, dict) and "name" in r]


def discover_runs(out: str | Path) -> list[Path]:
    """Every run folder (one holding ``run.json``) under a comparison folder ``out``."""
    return sorted(p.parent for p in Path(out).glob("*/*/gamma*/seed*/run.json"))


# ----------------------------------------------------------------------- writing


def write_tabular_evals(run_dir: Path, cfg: Config, results: list[tabular.SeedResult]) -> None:
    """``evals.jsonl``: one line per evaluation, with the mean training return since the
    previous one (the learning curves)."""
    every = cfg.tabular.eval_every
    lines = []
    for r in results:
        for e in r.evals:
            window = r.train_returns[max(0, e["episode"] - every) : e["episode"]]
            record = {"method": r.method, "gamma": r.gamma, "seed": r.seed, **e}
            lines.append(json.dumps({**record, "train_return": float(np.mean(window))}))
    atomic_write_text(run_dir / "evals.jsonl", "\n".join(lines) + "\n")


def write_tabular_policies(run_dir: Path, cfg: Config, results: list[tabular.SeedResult]) -> None:
    """``policies/{method}__g{gamma}__s{seed}.png``: each final greedy policy, traps ringed."""
    import cv2

    env = tabular.make_env(cfg)
    for r in results:
        img = cv2.cvtColor(tabular.policy_png(env, r), cv2.COLOR_RGB2BGR)
        ok, data = cv2.imencode(".png", img)
        if ok:
            atomic_write_bytes(
                run_dir / "policies" / f"{r.method}__g{r.gamma:g}__s{r.seed}.png", data.tobytes()
            )
    env.close()
