"""Checkpoints: model, optimisers, counters and RNG states in one atomic file.

A checkpoint is a ``torch.save`` dict loaded back with ``weights_only=True``; it carries a
format tag and the resolved config, and is checked on load so that a foreign, corrupted or
incompatible file gives one clear error instead of a traceback.
"""

from __future__ import annotations

import io
import pickle
import zipfile
from pathlib import Path
from typing import Any

import torch

from dreamer_lvs.config import unread_keys
from dreamer_lvs.io import atomic_write_bytes

FORMAT = "dreamer-lvs/checkpoint"
VERSION = 1
FILENAME = "checkpoint.pt"

# Config sections that must agree between a checkpoint and a resumed run.
COMPATIBLE_SECTIONS = ("env", "model", "behavior", "lvs")
COMPATIBLE_TRAIN_KEYS = ("method", "batch", "length", "capacity", "chunk")


class CheckpointError(ValueError):
    """A checkpoint that cannot be used, described in one line."""


def save_checkpoint(path: str | Path, payload: dict[str, Any]) -> None:
    """Write ``payload`` (plus the format tag) atomically to ``path``."""
    buffer = io.BytesIO()
    torch.save({"format": FORMAT, "version": VERSION, **payload}, buffer)
    atomic_write_bytes(path, buffer.getvalue())


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Read and validate a checkpoint (``weights_only=True``).

    Raises:
        CheckpointError: missing, unreadable, corrupted or foreign file.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"no checkpoint at '{path}'")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except (
        OSError,
        RuntimeError,
        EOFError,
        ValueError,
        pickle.UnpicklingError,
        zipfile.BadZipFile,
        KeyError,
        AttributeError,
    ) as exc:
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise CheckpointError(f"checkpoint '{path}' is corrupted or unreadable: {reason}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise CheckpointError(f"'{path}' is not a dreamer-lvs checkpoint")
    if data.get("version") != VERSION:
        raise CheckpointError(
            f"checkpoint '{path}' has format version {data.get('version')}, expected {VERSION}"
        )
    for key in ("agent", "optimisers", "counters", "rng", "config"):
        if key not in data:
            raise CheckpointError(f"checkpoint '{path}' lacks '{key}'")
    return data


def incompatibilities(
    saved: dict[str, Any], current: dict[str, Any], defaults: dict[str, Any] | None = None
) -> list[str]:
    """Dotted keys whose values differ between a checkpoint's config and a resumed one.

    A key the checkpoint's config does not have (one added to the project after it was
    written) is compatible when its current value is its default in ``defaults`` (the
    dataclass defaults, which keep the behaviour the checkpoint was trained with). Keys
    the current run's method never reads (:func:`~dreamer_lvs.config.unread_keys`) are
    not compared; a change of method itself shows as ``train.method``.
    """
    free = unread_keys(current.get("train", {}).get("method", "dreamer"))
    diffs = []
    for section in COMPATIBLE_SECTIONS:
        if section == "lvs" and section not in saved:
            continue  # checkpoints from before LVS (only method dreamer existed)
        a, b = saved.get(section, {}), current.get(section, {})
        base = (defaults or {}).get(section, {})
        for key in sorted(set(a) | set(b)):
            if key not in a and key in base and b.get(key) == base[key]:
                continue  # added later, at the default the checkpoint ran with
            if a.get(key) != b.get(key) and f"{section}.{key}" not in free:
                diffs.append(f"{section}.{key}")
    for key in COMPATIBLE_TRAIN_KEYS:
        if saved.get("train", {}).get(key) != current.get("train", {}).get(key):
            diffs.append(f"train.{key}")
    return diffs
