"""Replay: chunk files with exact counts, loading back, resume limits, uniform sampling."""

import numpy as np
import pytest

from dreamer_lvs.replay import Replay


def step(i, first=False):
    return {
        "vector": np.array([i, -i], np.float32),
        "action": np.zeros(2, np.float32),
        "reward": np.float32(i),
        "is_first": np.bool_(first),
        "is_last": np.bool_(False),
        "is_terminal": np.bool_(False),
    }


def test_chunks_written_with_exact_counts(tmp_path):
    replay = Replay(capacity=100, length=4, seed=0, directory=tmp_path, chunk=10)
    for i in range(25):
        replay.add(step(i, first=i == 0))
    files = Replay.chunk_files(tmp_path)
    assert [f.name for f in files] == ["chunk-000000.npz", "chunk-000001.npz"]
    for f in files:
        with np.load(f) as npz:
            assert len(npz["reward"]) == 10
    replay.flush()  # the partial chunk in progress
    files = Replay.chunk_files(tmp_path)
    assert len(files) == 3
    with np.load(files[-1]) as npz:
        assert npz["reward"].tolist() == list(range(20, 25))
    assert not list(tmp_path.glob("*.tmp"))  # atomic writes leave no temp files


def test_chunks_are_compressed_and_stored_chunks_still_load(tmp_path):
    frame = np.zeros((32, 32, 3), np.uint8)  # a grid world's frame: mostly one colour
    replay = Replay(capacity=100, length=4, seed=0, directory=tmp_path, chunk=10)
    for i in range(10):
        replay.add({**step(i), "image": frame + i})
    (path,) = Replay.chunk_files(tmp_path)
    assert path.stat().st_size < 10 * frame.nbytes / 10
    with np.load(path) as npz:  # an earlier version's uncompressed chunk, same arrays
        arrays = {k: npz[k] for k in npz.files}
    np.savez(tmp_path / "chunk-000001.npz", **arrays)
    fresh = Replay(capacity=100, length=4, seed=0, directory=tmp_path, chunk=10)
    assert fresh.load() == 20
    assert np.array_equal(fresh.data["image"][10:20], fresh.data["image"][:10])
    assert fresh.data["image"][19].max() == 9


def test_load_restores_stream_and_respects_limit(tmp_path):
    replay = Replay(capacity=100, length=4, seed=0, directory=tmp_path, chunk=10)
    for i in range(30):
        replay.add(step(i))
    fresh = Replay(capacity=100, length=4, seed=0, directory=tmp_path, chunk=10)
    assert fresh.load() == 30
    assert np.array_equal(fresh.data["reward"][:30], np.arange(30, dtype=np.float32))
    # A checkpoint that knew 20 steps: the third chunk is set aside, not deleted.
    limited = Replay(capacity=100, length=4, seed=0, directory=tmp_path, chunk=10)
    assert limited.load(limit=20) == 20
    assert len(Replay.chunk_files(tmp_path)) == 2
    assert (tmp_path / "chunk-000002.npz.after-checkpoint").is_file()
    limited.add(step(99))
    for i in range(9):
        limited.add(step(100 + i))
    assert (tmp_path / "chunk-000002.npz").is_file()  # the next chunk takes the freed index


def test_a_killed_run_loses_only_the_chunk_in_progress(tmp_path):
    replay = Replay(capacity=100, length=4, seed=0, directory=tmp_path, chunk=8)
    for i in range(21):  # 2 full chunks + 5 pending steps, then the process dies
        replay.add(step(i))
    again = Replay(capacity=100, length=4, seed=0, directory=tmp_path, chunk=8)
    assert again.load() == 16


def test_sample_shapes_windows_and_first_flag():
    replay = Replay(capacity=50, length=5, seed=1)
    for i in range(40):
        replay.add(step(i))
    batch = replay.sample(6)
    assert batch["vector"].shape == (6, 5, 2) and batch["reward"].shape == (6, 5)
    # Windows are consecutive steps, and each starts with is_first (fresh model state).
    assert np.all(np.diff(batch["reward"], axis=1) == 1)
    assert np.all(batch["is_first"][:, 0]) and not np.any(batch["is_first"][:, 1:])


def test_sampling_is_seeded_and_uniform_over_valid_starts():
    def draws(seed):
        replay = Replay(capacity=100, length=4, seed=seed)
        for i in range(20):
            replay.add(step(i))
        return replay.sample(2000)["reward"][:, 0]

    a, b = draws(3), draws(3)
    assert np.array_equal(a, b)
    counts = np.bincount(a.astype(int), minlength=17)
    assert counts.min() > 0 and len(counts) == 17  # starts 0..16 all drawn, none later
    assert counts.max() < 2 * counts.mean()


def test_recent_fraction_draws_that_share_from_the_newest_steps():
    """recent=0.25, recent_steps=10 over 100 steps: the last quarter of every batch starts
    inside steps 90..96 (windows of 4 ending by step 99), the rest uniformly."""
    replay = Replay(capacity=1000, length=4, seed=0, recent=0.25, recent_steps=10)
    for i in range(100):
        replay.add(step(i))
    firsts = np.stack([replay.sample(8)["reward"][:, 0] for _ in range(200)])  # (200, 8)
    fresh, rest = firsts[:, 6:], firsts[:, :6]
    assert fresh.min() == 90 and fresh.max() == 96
    assert rest.min() < 10 and rest.max() > 90  # the uniform share spans the whole replay
    np.testing.assert_array_equal(  # windows stay consecutive
        np.diff(replay.sample(8)["reward"], axis=1), np.ones((8, 3))
    )
    small = Replay(capacity=1000, length=4, seed=0, recent=1.0, recent_steps=50)
    for i in range(20):
        small.add(step(i))  # fewer steps than the window: all of them
    assert small.sample(500)["reward"][:, 0].max() == 16
    with pytest.raises(ValueError, match="recent"):
        Replay(capacity=10, length=4, seed=0, recent=1.5)


def test_capacity_keeps_the_most_recent_steps():
    replay = Replay(capacity=10, length=3, seed=0)
    for i in range(25):
        replay.add(step(i))
    assert len(replay) == 10
    firsts = replay.sample(500)["reward"][:, 0]
    assert firsts.min() >= 15 and firsts.max() <= 22  # never wraps across the write head


def test_errors():
    with pytest.raises(ValueError, match="capacity"):
        Replay(capacity=3, length=4, seed=0)
    replay = Replay(capacity=10, length=4, seed=0)
    replay.add(step(0))
    with pytest.raises(ValueError, match="fewer than"):
        replay.sample(1)
    with pytest.raises(ValueError, match="keys"):
        replay.add({"other": np.zeros(1)})
