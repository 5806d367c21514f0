"""Dreamer training end to end with the tiny preset: run folder, checkpoints, resume,
determinism, a SIGKILL mid-run, evaluation and bad input."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from helpers import TINY

from dreamer_lvs.checkpoint import load_checkpoint
from dreamer_lvs.logger import read_jsonl
from dreamer_lvs.replay import Replay


@pytest.fixture(autouse=True)
def _home(tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.chdir(tmp_path)


def train(run_cli, logdir, *extra):
    method = [] if "--method" in extra else ["--method", "dreamer"]
    argv = ["train", "--env", "cliff", "--logdir", str(logdir), *method, *TINY, *extra]
    code, out, err = run_cli(argv)
    assert code == 0, err
    run_dir = Path(out.strip().splitlines()[-1])
    assert run_dir.parent == Path(logdir)
    return run_dir, out, err


def test_tiny_pixel_run_writes_a_complete_run_folder(run_cli, tmp_path):
    run_dir, out, err = train(run_cli, tmp_path / "logs", "--obs", "pixels", "--steps", "120")
    assert [p.name for p in (tmp_path / "logs").iterdir()] == [run_dir.name]  # exactly one
    assert run_dir.name.startswith("cliff__dreamer__0__")
    for name in (
        "config.yaml",
        "metrics.jsonl",
        "episodes.jsonl",
        "evals.jsonl",
        "results.json",
        "checkpoint.pt",
    ):
        assert (run_dir / name).is_file(), name
    assert list((run_dir / "tensorboard").glob("events.out.tfevents.*"))
    assert Replay.chunk_files(run_dir / "replay")
    assert "parameters:" in err and "encoder" in err
    results = json.loads((run_dir / "results.json").read_text())
    assert (
        results["env_steps"] == 120 and results["updates"] == 81
    )  # 1 per step (32 / (4 * 8)) from step 40 on
    assert results["completed"] and results["nonfinite_updates"] == 0
    evals = read_jsonl(run_dir / "evals.jsonl")
    assert [(e["env_step"], e["final"]) for e in evals] == [(60, False), (120, False), (120, True)]
    assert [len(e["returns"]) for e in evals] == [2, 2, 4]  # tiny: train.final_episodes=4
    metrics = read_jsonl(run_dir / "metrics.jsonl")
    assert metrics[-1]["env_step"] == 120 and "loss/image" in metrics[-1]
    episodes = read_jsonl(run_dir / "episodes.jsonl")
    assert episodes and {"return", "length", "success", "env_step"} <= set(episodes[0])
    assert "final greedy return" in out


def test_default_method_is_lvs_and_until_solved_stops_at_the_confirmation(run_cli, tmp_path):
    logdir = tmp_path / "logs"
    argv = ["train", "--logdir", str(logdir), *TINY, "--steps", "120", "--until-solved"]
    code, out, err = run_cli([*argv, "--set", "train.solve_at=0", "--set", "record.every=1"])
    assert code == 0, err
    lines = out.strip().splitlines()
    run_dir = Path(lines[-1])
    assert run_dir.name.startswith("cliff__lvs__0__")  # cliff, lvs: the defaults
    results = json.loads((run_dir / "results.json").read_text())
    assert results["solved"] is True and results["env_steps"] == 60  # the first evaluation
    assert lines[-3].startswith("solved: greedy ")
    assert lines[-2] == f"watch it: dreamer-lvs replay {run_dir}"


def test_world_model_loss_falls(run_cli, tmp_path):
    run_dir, _, _ = train(
        run_cli,
        tmp_path / "logs",
        "--obs",
        "vector",
        "--steps",
        "400",
        "--set",
        "train.eval_every=400",
    )
    losses = [m["loss/model"] for m in read_jsonl(run_dir / "metrics.jsonl") if "loss/model" in m]
    assert len(losses) >= 10
    assert np.mean(losses[-3:]) < 0.8 * np.mean(losses[:3]), losses


def test_same_seed_same_updates(run_cli, tmp_path):
    a, _, _ = train(run_cli, tmp_path / "a", "--obs", "pixels", "--steps", "70")
    b, _, _ = train(run_cli, tmp_path / "b", "--obs", "pixels", "--steps", "70")
    sa = load_checkpoint(a / "checkpoint.pt")["agent"]
    sb = load_checkpoint(b / "checkpoint.pt")["agent"]
    assert sa.keys() == sb.keys()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    ma = [m.get("loss/model") for m in read_jsonl(a / "metrics.jsonl")]
    mb = [m.get("loss/model") for m in read_jsonl(b / "metrics.jsonl")]
    assert ma == mb
    c, _, _ = train(run_cli, tmp_path / "c", "--obs", "pixels", "--steps", "70", "--seed", "1")
    sc = load_checkpoint(c / "checkpoint.pt")["agent"]
    assert not all(torch.equal(sa[k], sc[k]) for k in sa)


def test_resume_continues_counters_replay_and_optimisers(run_cli, tmp_path):
    run_dir, _, _ = train(run_cli, tmp_path / "logs", "--obs", "vector", "--steps", "100")
    first = load_checkpoint(run_dir / "checkpoint.pt")
    c0 = first["counters"]
    assert c0["env_steps"] == 100 and c0["updates"] == 61
    code, out, err = run_cli(["train", "--resume", str(run_dir), "--steps", "150", "--quiet"])
    assert code == 0, err
    assert out.strip().splitlines()[-1] == str(run_dir)
    second = load_checkpoint(run_dir / "checkpoint.pt")
    c1 = second["counters"]
    assert c1["env_steps"] == 150 and c1["updates"] == 111
    assert c1["episodes"] >= c0["episodes"] and c1["evals"] == c0["evals"] + 1
    assert c1["replay_steps"] > c0["replay_steps"]
    assert second["optimisers"]["model"]["state"][0]["step"] == 111  # Adam state carried over
    steps = [e["env_step"] for e in read_jsonl(run_dir / "episodes.jsonl")]
    assert steps == sorted(steps)


def long_run(logdir: Path) -> list[str]:
    """A training command line that runs until it is stopped."""
    cli = [sys.executable, "-m", "dreamer_lvs", "train", "--env", "cliff", "--obs", "vector"]
    return [*cli, "--logdir", str(logdir), *TINY, "--steps", "100000"]


@pytest.mark.slow
def test_sigkill_mid_run_then_resume(tmp_path):
    logdir = tmp_path / "logs"
    cmd = [*long_run(logdir), "--set", "train.checkpoint_every=10", "--set", "train.chunk=16"]
    env = {**os.environ, "HOME": str(tmp_path / "home")}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.time() + 300
        while time.time() < deadline:
            runs = list(logdir.glob("cliff__*"))
            if runs and (runs[0] / "checkpoint.pt").is_file():
                ckpt = load_checkpoint(runs[0] / "checkpoint.pt")
                if ckpt["counters"]["updates"] >= 30:
                    break
            time.sleep(0.2)
        else:
            pytest.fail("no checkpoint after 300 s")
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    run_dir = runs[0]
    saved = load_checkpoint(run_dir / "checkpoint.pt")["counters"]  # the last one on disk
    on_disk = Replay(10**6, 8, 0, run_dir / "replay")
    persisted = on_disk.load()  # everything complete on disk (loading does not modify files
    assert persisted >= saved["replay_steps"]  # when no limit is given)
    target = saved["env_steps"] + 30
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "dreamer_lvs",
            "train",
            "--resume",
            str(run_dir),
            "--steps",
            str(target),
            "--quiet",
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    after = load_checkpoint(run_dir / "checkpoint.pt")["counters"]
    assert after["env_steps"] == target
    assert after["updates"] > saved["updates"]
    # The resumed replay holds exactly the checkpoint's steps plus the new ones: chunks
    # written after the checkpoint are set aside (renamed), nothing is lost or duplicated.
    reloaded = Replay(10**6, 8, 0, run_dir / "replay")
    assert reloaded.load() == after["replay_steps"]
    assert after["replay_steps"] >= saved["replay_steps"] + 30
    aside = list((run_dir / "replay").glob("*.after-checkpoint"))
    assert sum(len(np.load(p, allow_pickle=False)["reward"]) for p in aside) == (
        persisted - saved["replay_steps"]
    ) or (persisted == saved["replay_steps"] and not aside)


def test_eval_json_and_text(run_cli, tmp_path):
    run_dir, _, _ = train(run_cli, tmp_path / "logs", "--obs", "vector", "--steps", "60")
    code, out, err = run_cli(["eval", str(run_dir), "--episodes", "3", "--json"])
    assert code == 0, err
    data = json.loads(out)
    assert set(data) == {
        "mean_return", "std_return", "success_rate", "episodes", "trap_states",
        "trap_states_held", "cycle_rate", "revisit_precision", "revisit_recall", "start_values",
    }  # fmt: skip
    assert data["episodes"] == 3 and 0.0 <= data["success_rate"] <= 1.0
    assert isinstance(data["trap_states"], int) and 0.0 <= data["cycle_rate"] <= 1.0
    assert 0 <= data["trap_states_held"] <= data["trap_states"]
    assert set(data["start_values"]) == {"v"}
    code, out, _ = run_cli(["eval", str(run_dir), "--episodes", "2"])
    assert code == 0 and "success rate" in out and "trap states" in out


def one_line_error(code, err):
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def test_bad_input_is_one_line_and_exit_2(run_cli, tmp_path):
    run_dir, _, _ = train(run_cli, tmp_path / "logs", "--obs", "vector", "--steps", "60")
    ckpt = run_dir / "checkpoint.pt"
    good = ckpt.read_bytes()
    cases = [
        (["train", "--env", "nope"], "unknown world"),
        (["train", "--method", "ppo"], "unknown method"),
        (["train", "--size", "huge"], "unknown size"),
        (["train", "--set", "model.deterr=3"], "model.deter"),
        (["train", "--set", "novalue"], "malformed override"),
        (["train", "--steps", "0"], "positive"),
        (["eval", str(tmp_path / "missing")], "not a run folder"),
        (["train", "--resume", str(tmp_path / "missing")], "not a run folder"),
        (["train", "--resume", str(run_dir), "--env", "gathering"], "--resume"),
        (["train", "--resume", str(run_dir), "--set", "model.deter=64"], "model.deter"),
    ]
    for argv, needle in cases:
        line = one_line_error(*run_cli(argv)[::2])
        assert needle in line, (argv, line)
    ckpt.write_bytes(good[: len(good) // 2])  # truncated
    assert "corrupted" in one_line_error(*run_cli(["eval", str(run_dir)])[::2])
    torch.save({"weights": torch.zeros(3)}, ckpt)  # foreign
    assert "not a dreamer-lvs checkpoint" in one_line_error(*run_cli(["eval", str(run_dir)])[::2])
    ckpt.write_bytes(b"garbage")
    line = one_line_error(*run_cli(["train", "--resume", str(run_dir), "--quiet"])[::2])
    assert "corrupted" in line
    ckpt.write_bytes(good)  # nothing above modified the run's other files
    assert (run_dir / "config.yaml").is_file()
    code, _, err = run_cli(["eval", str(run_dir), "--episodes", "1"])
    assert code == 0, err


def test_non_finite_loss_skips_the_update_and_is_counted():
    import worlds
    from dreamer_lvs.config import load_config, train_presets
    from dreamer_lvs.trainer import build_agent

    cfg = load_config(train_presets("cliff", "tiny"), ["env.name=cliff"])
    torch.manual_seed(0)
    env = worlds.make("cliff")
    agent = build_agent(cfg, env, torch.device("cpu"))
    B, T = 2, 4
    batch = {
        "vector": torch.rand(B, T, 2),
        "action": torch.zeros(B, T, 4),
        "reward": torch.full((B, T), float("nan")),
        "is_first": torch.zeros(B, T, dtype=torch.bool),
        "is_terminal": torch.zeros(B, T, dtype=torch.bool),
    }
    before = {k: v.clone() for k, v in agent.wm.state_dict().items()}
    metrics = agent.train_step(batch)
    assert metrics["update_ok"] == 0.0 and agent.nonfinite >= 1
    after = agent.wm.state_dict()
    assert all(torch.equal(before[k], after[k]) for k in before)  # world model untouched
    batch["reward"] = torch.zeros(B, T)
    assert agent.train_step(batch)["update_ok"] == 1.0


def test_sigint_saves_and_exits_cleanly(tmp_path):
    logdir = tmp_path / "logs"
    cmd = long_run(logdir)
    env = {**os.environ, "HOME": str(tmp_path / "home")}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and not list(logdir.glob("*/metrics.jsonl")):
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    run_dir = Path(out.strip().splitlines()[-1])
    counters = load_checkpoint(run_dir / "checkpoint.pt")["counters"]
    assert 0 < counters["env_steps"] < 100000
    results = json.loads((run_dir / "results.json").read_text())
    assert results["env_steps"] == counters["env_steps"] and not results["completed"]


def test_resume_accepts_keys_added_after_the_checkpoint_at_their_defaults():
    from dreamer_lvs.checkpoint import incompatibilities
    from dreamer_lvs.config import Config, config_to_dict, load_config

    defaults = config_to_dict(Config())
    current = config_to_dict(load_config(overrides=["train.method=lvs"]))
    saved = json.loads(json.dumps(current))
    del saved["lvs"]["explore_steps"], saved["lvs"]["explore_final"]  # an older checkpoint
    assert incompatibilities(saved, current, defaults) == []
    changed = config_to_dict(load_config(overrides=["train.method=lvs", "lvs.explore_steps=10"]))
    assert incompatibilities(saved, changed, defaults) == ["lvs.explore_steps"]
    assert incompatibilities(current, changed, defaults) == ["lvs.explore_steps"]
    # Without the defaults every missing key is a difference.
    assert incompatibilities(saved, current) == ["lvs.explore_final", "lvs.explore_steps"]


def test_resume_ignores_lvs_keys_the_method_never_reads():
    from dreamer_lvs.checkpoint import incompatibilities
    from dreamer_lvs.config import config_to_dict, load_config

    for method in ("dreamer", "ta"):
        saved = config_to_dict(load_config(overrides=[f"train.method={method}"]))
        tie = load_config(overrides=[f"train.method={method}", "lvs.tie=0.05"])
        assert incompatibilities(saved, config_to_dict(tie)) == []
        threshold = load_config(overrides=[f"train.method={method}", "lvs.threshold=0.2"])
        assert incompatibilities(saved, config_to_dict(threshold)) == ["lvs.threshold"]
    saved = config_to_dict(load_config(overrides=["train.method=lvs"]))
    tie = load_config(overrides=["train.method=lvs", "lvs.tie=0.05"])
    assert incompatibilities(saved, config_to_dict(tie)) == ["lvs.tie"]
    # Switching an LVS checkpoint to Dreamer is a method change, never a silent resume.
    dreamer = load_config(overrides=["train.method=dreamer", "lvs.tie=0.05"])
    assert incompatibilities(saved, config_to_dict(dreamer)) == ["train.method"]


def test_bf16_warning_only_where_the_cpu_emulates_it(monkeypatch):
    from types import SimpleNamespace

    from dreamer_lvs.agent import bf16_warning

    def agent(bf16, device):
        return SimpleNamespace(bf16=bf16, device=torch.device(device))

    for name in ("_is_avx512_bf16_supported", "_is_amx_tile_supported"):
        monkeypatch.setattr(torch.cpu, name, lambda: False, raising=False)
    assert "2x slower" in bf16_warning(agent(True, "cpu"))
    assert bf16_warning(agent(False, "cpu")) is None
    assert bf16_warning(agent(True, "cuda")) is None
    monkeypatch.setattr(torch.cpu, "_is_amx_tile_supported", lambda: True, raising=False)
    assert bf16_warning(agent(True, "cpu")) is None
