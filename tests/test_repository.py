"""The repository keeps run state out of git: no big tracked files, run state ignored."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LIMIT = 1024 * 1024  # bytes: the largest tracked file outside LARGE_FIGURES
LARGE_FIGURES: frozenset[str] = frozenset()  # tracked figures allowed over LIMIT (none)
RUN = "runs/doom/lvs/gamma1/seed0"  # a run folder outside logs/ and results/ (ignored there)
RUN_STATE = (  # what a run folder holds that must never be committed
    f"{RUN}/checkpoint.pt",
    "model.pt",
    f"{RUN}/replay/chunk-000003.npz",
    f"{RUN}/replay/chunk-000004.npz.after-checkpoint",
    f"{RUN}/recordings/eval-000001.rrd",
    f"{RUN}/.results.json.abc123.tmp",
)


def git(*args: str, cwd: Path = ROOT) -> str:
    return subprocess.run(
        ["git", *args], cwd=cwd, capture_output=True, text=True, check=True
    ).stdout


def oversized(root: Path, allowed: frozenset[str] = LARGE_FIGURES) -> list[str]:
    """Tracked files of the work tree at ``root`` larger than LIMIT and not allowed."""
    names = git("ls-files", "-z", cwd=root).split("\0")
    paths = [n for n in names if n and (root / n).is_file()]
    return [n for n in paths if (root / n).stat().st_size > LIMIT and n not in allowed]


def in_work_tree() -> bool:
    if shutil.which("git") is None:
        return False
    done = subprocess.run(
        ["git", "rev-parse", "--is-inside-work-tree"], cwd=ROOT, capture_output=True, text=True
    )
    return done.returncode == 0 and done.stdout.strip() == "true"


needs_git = pytest.mark.skipif(
    not in_work_tree() and not os.environ.get("CI"),
    reason="not a git work tree (CI, which always has one, fails here instead)",
)


@needs_git
def test_no_tracked_file_is_over_a_mebibyte():
    assert oversized(ROOT) == [], "commit no run state or big files (see .gitignore)"
    for name in LARGE_FIGURES:  # the allow-list names tracked figures only
        assert name.endswith((".png", ".jpg", ".svg")) and (ROOT / name).is_file(), name


@needs_git
def test_run_state_is_ignored():
    done = subprocess.run(
        ["git", "check-ignore", "--no-index", *RUN_STATE], cwd=ROOT, capture_output=True, text=True
    )
    ignored = set(done.stdout.split())
    assert ignored == set(RUN_STATE), f"not ignored: {sorted(set(RUN_STATE) - ignored)}"
    kept = [f"{RUN}/config.yaml", f"{RUN}/results.json", "results/grid/report.json"]
    done = subprocess.run(["git", "check-ignore", "--no-index", *kept], cwd=ROOT)
    assert done.returncode == 1  # a run's summaries are not


@pytest.mark.skipif(shutil.which("git") is None, reason="git is not installed")
def test_the_size_check_flags_a_byte_over_the_limit(tmp_path):
    git("init", "-q", cwd=tmp_path)
    (tmp_path / "exact.bin").write_bytes(b"0" * LIMIT)
    (tmp_path / "over.bin").write_bytes(b"0" * (LIMIT + 1))
    (tmp_path / "figure.png").write_bytes(b"0" * (LIMIT + 1))
    (tmp_path / "untracked.bin").write_bytes(b"0" * (2 * LIMIT))
    git("add", "exact.bin", "over.bin", "figure.png", cwd=tmp_path)
    assert oversized(tmp_path, frozenset({"figure.png"})) == ["over.bin"]
    assert sorted(oversized(tmp_path, frozenset())) == ["figure.png", "over.bin"]
