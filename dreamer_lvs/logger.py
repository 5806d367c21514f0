"""Run-folder logging: JSON-lines files and TensorBoard event files.

``metrics.jsonl`` (averaged losses and speeds), ``episodes.jsonl`` (one line per training
episode) and ``evals.jsonl`` (one line per greedy evaluation) are appended line by line
and flushed, so a killed run keeps every complete line.
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from pathlib import Path
from typing import Any


class RunLogger:
    """Appends records to the JSON-lines files of a run folder and to TensorBoard."""

    def __init__(
        self, run_dir: str | Path, tensorboard: bool = True, purge_step: int | None = None
    ):
        self.dir = Path(run_dir)
        self.files: dict[str, Any] = {}
        self.writer = None
        if tensorboard:  # purge_step: TensorBoard hides events from it on (a resume)
            from torch.utils.tensorboard import SummaryWriter

            self.writer = SummaryWriter(str(self.dir / "tensorboard"), purge_step=purge_step)
        self.sums: dict[str, float] = defaultdict(float)
        self.counts: dict[str, int] = defaultdict(int)

    def write(self, name: str, record: dict[str, Any], step: int | None = None) -> None:
        """Append ``record`` to ``{name}.jsonl``; numeric fields also go to TensorBoard."""
        if name not in self.files:
            self.files[name] = open(self.dir / f"{name}.jsonl", "a", encoding="utf-8")  # noqa: SIM115
        f = self.files[name]
        f.write(json.dumps(_clean(record)) + "\n")
        f.flush()
        if self.writer is not None and step is not None:
            for key, value in record.items():
                numeric = isinstance(value, int | float) and not isinstance(value, bool)
                if numeric and math.isfinite(value):
                    self.writer.add_scalar(f"{name}/{key}", value, step)

    def accumulate(self, metrics: dict[str, float]) -> None:
        """Add update metrics to the running means of the next :meth:`means` call."""
        for key, value in metrics.items():
            if math.isfinite(value):
                self.sums[key] += value
                self.counts[key] += 1

    def means(self) -> dict[str, float]:
        """Means of the accumulated metrics since the last call (then reset)."""
        out = {k: self.sums[k] / self.counts[k] for k in self.sums if self.counts[k]}
        self.sums.clear()
        self.counts.clear()
        return out

    def close(self) -> None:
        for f in self.files.values():
            f.close()
        self.files.clear()
        if self.writer is not None:
            self.writer.close()
            self.writer = None


def _clean(record: dict[str, Any]) -> dict[str, Any]:
    """JSON-safe values: non-finite floats become None."""
    return {
        k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in record.items()
    }


def read_jsonl(path: str | Path) -> list[dict[str, Any]]:
    """Records of a JSON-lines file; a torn last line (killed run) is skipped."""
    out = []
    path = Path(path)
    if not path.is_file():
        return out
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return out
