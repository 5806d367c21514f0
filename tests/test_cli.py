"""Tests for the command line: help, ``envs``, ``tabular`` outputs and one-line usage errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from dreamer_lvs.config import load_config

RESULT_KEYS = {
    "env",
    "method",
    "gamma",
    "seeds",
    "final_mean",
    "final_std",
    "cv",
    "train_mean",
    "final_trap_seeds",
    "trap_evals",
    "per_seed",
}


def run_module(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "dreamer_lvs.cli", *args],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=Path(__file__).resolve().parent.parent,
    )


def tabular_args(logdir: Path, *extra: str) -> list[str]:
    return ["tabular", "--jobs", "1", "--json", "--logdir", str(logdir), *extra]


def assert_usage_error(code: int, out: str, err: str) -> None:
    assert code == 2, (code, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].strip(), err
    assert "Traceback" not in err
    assert out == ""


# ------------------------------------------------------------------------------- help


def test_module_help_in_subprocess():
    proc = run_module("--help")
    assert proc.returncode == 0, proc.stderr
    assert "envs" in proc.stdout and "tabular" in proc.stdout
    assert "Traceback" not in proc.stderr


def test_module_usage_error_in_subprocess(tmp_path):
    proc = run_module(*tabular_args(tmp_path, "--env", "nowhere"))
    assert_usage_error(proc.returncode, proc.stdout, proc.stderr)
    assert "unknown world 'nowhere'" in proc.stderr


@pytest.mark.parametrize("command", [[], ["envs"], ["tabular"]])
def test_help(run_cli, command):
    code, out, err = run_cli([*command, "--help"])
    assert code == 0
    assert out.startswith("usage:")
    if command == ["tabular"]:
        for option in ("--env", "--method", "--gamma", "--seeds", "--episodes", "--set"):
            assert option in out


# ------------------------------------------------------------------------------- envs


def test_envs_text(run_cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # ViZDoom writes a _vizdoom folder into the working directory
    code, out, err = run_cli(["envs"])
    assert code == 0
    assert "worlds/CliffWalking-v0  (cliff)  horizon 100" in out
    assert "worlds/Gathering-v0  (gathering)  horizon 150" in out


def test_envs_json(run_cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, _ = run_cli(["envs", "--json"])
    assert code == 0
    rows = json.loads(out)
    assert [row["short"] for row in rows] == ["cliff", "gathering", "doom", "jaco", "youbot"]
    assert [row["id"] for row in rows][:2] == ["worlds/CliffWalking-v0", "worlds/Gathering-v0"]
    assert [row["horizon"] for row in rows] == [100, 150, 300, 100, 200]
    assert [row["max_return"] for row in rows] == [1.0, 3.0, 1.0, 1.0, 6.0]
    actions = ["Discrete(4)", "Discrete(4)", "Discrete(3)", "Discrete(4)", "Discrete(3)"]
    assert [row["action_space"] for row in rows] == actions
    for row in rows:
        assert set(row["observation_spaces"]) == {"vector", "pixels"}
        assert "(64, 64, " in row["observation_spaces"]["pixels"]
        assert row["description"]
    assert "(2,)" in rows[0]["observation_spaces"]["vector"]
    assert "(5,)" in rows[1]["observation_spaces"]["vector"]


# ---------------------------------------------------------------------------- tabular


def test_tabular_json_output_and_run_folder(run_cli, tmp_path):
    argv = tabular_args(tmp_path, "--env", "cliff", "--method", "lvs", "--seeds", "2")
    code, out, err = run_cli([*argv, "--episodes", "100"])
    assert code == 0, err
    assert len(out.strip().splitlines()) == 1  # exactly one JSON object
    output = json.loads(out)
    assert set(output) == {"results", "run_dir"}
    (row,) = output["results"]
    assert set(row) >= RESULT_KEYS
    assert (row["env"], row["method"], row["gamma"], row["seeds"]) == ("cliff", "lvs", 1.0, 2)
    assert [p["seed"] for p in row["per_seed"]] == [0, 1]
    for per_seed in row["per_seed"]:
        assert {"seed", "final", "final_trap"} <= set(per_seed)
        assert 0.0 <= per_seed["final"] <= 1.0
    finals = [p["final"] for p in row["per_seed"]]
    assert row["final_mean"] == pytest.approx(sum(finals) / 2)
    assert row["final_std"] == pytest.approx(abs(finals[0] - finals[1]) / 2)

    run_dir = Path(output["run_dir"])
    assert run_dir.is_dir() and run_dir.parent == tmp_path
    cfg = load_config([run_dir / "config.yaml"])
    assert cfg.env.name == "cliff"
    assert cfg.tabular.episodes == 100
    assert cfg.logdir == str(tmp_path)
    assert json.loads((run_dir / "results.json").read_text()) == output
    lines = (run_dir / "evals.jsonl").read_text().splitlines()
    evals = [json.loads(line) for line in lines]
    assert len(evals) == 4  # 2 seeds x evaluations at episodes 50 and 100
    assert [(e["seed"], e["episode"]) for e in evals] == [(0, 50), (0, 100), (1, 50), (1, 100)]
    for e in evals:
        assert e["method"] == "lvs" and e["gamma"] == 1.0
        assert {"mean_return", "exact_return", "trap", "train_return"} <= set(e)


def test_tabular_one_row_per_gamma_and_method(run_cli, tmp_path):
    argv = tabular_args(tmp_path, "--method", "mc,ta", "lvs", "--gamma", "1", "0.9")
    code, out, err = run_cli([*argv, "--seeds", "1", "--episodes", "50"])
    assert code == 0, err
    rows = json.loads(out)["results"]
    assert [(r["gamma"], r["method"]) for r in rows] == [
        (1.0, "mc"),
        (1.0, "ta"),
        (1.0, "lvs"),
        (0.9, "mc"),
        (0.9, "ta"),
        (0.9, "lvs"),
    ]
    assert all(r["seeds"] == 1 for r in rows)


def test_tabular_gathering_first_seed(run_cli, tmp_path):
    argv = tabular_args(tmp_path, "--env", "gathering", "--method", "mc", "--first-seed", "5")
    code, out, err = run_cli([*argv, "--seeds", "1", "--episodes", "20"])
    assert code == 0, err
    (row,) = json.loads(out)["results"]
    assert row["env"] == "gathering"
    assert [p["seed"] for p in row["per_seed"]] == [5]
    assert 0.0 <= row["final_mean"] <= 3.0


def test_tabular_seed_key_starts_the_range(run_cli, tmp_path):
    argv = tabular_args(tmp_path, "--method", "mc", "--set", "seed=7")
    code, out, err = run_cli([*argv, "--seeds", "2", "--episodes", "20"])
    assert code == 0, err
    (row,) = json.loads(out)["results"]
    assert [p["seed"] for p in row["per_seed"]] == [7, 8]


def test_tabular_parallel_equals_serial(run_cli, tmp_path):
    results = []
    for jobs in ("1", "2"):
        argv = ["tabular", "--method", "lvs", "ta", "--seeds", "2", "--episodes", "60"]
        argv += ["--jobs", jobs, "--json", "--logdir", str(tmp_path / jobs)]
        code, out, err = run_cli(argv)
        assert code == 0, err
        results.append(json.loads(out)["results"])
    assert results[0] == results[1]


def test_tabular_text_output(run_cli, tmp_path):
    argv = ["tabular", "--method", "mc", "--seeds", "1", "--episodes", "20", "--jobs", "1"]
    code, out, err = run_cli([*argv, "--logdir", str(tmp_path)])
    assert code == 0, err
    lines = out.strip().splitlines()
    assert lines[0].startswith("cliff: final performance")
    assert any(line.startswith("mc ") for line in lines)
    assert Path(lines[-1]).is_dir()


def test_tabular_config_file_and_set(run_cli, tmp_path):
    preset = tmp_path / "mine.yaml"
    preset.write_text("tabular:\n  eval_every: 10\n  lr: 0.2\n")
    argv = tabular_args(tmp_path, "--method", "mc", "--seeds", "1", "--config", str(preset))
    code, out, err = run_cli([*argv, "--set", "tabular.episodes=30"])
    assert code == 0, err
    run_dir = Path(json.loads(out)["run_dir"])
    cfg = load_config([run_dir / "config.yaml"])
    assert (cfg.tabular.eval_every, cfg.tabular.lr, cfg.tabular.episodes) == (10, 0.2, 30)
    assert len((run_dir / "evals.jsonl").read_text().splitlines()) == 3  # episodes 10, 20, 30


# ---------------------------------------------------------------------- usage errors


BAD_ARGS = {
    "unknown world": ["--env", "nowhere"],
    "unknown method": ["--method", "dqn"],
    "negative seeds": ["--seeds", "-1"],
    "zero seeds": ["--seeds", "0"],
    "non-numeric seeds": ["--seeds", "two"],
    "negative episodes": ["--episodes", "-5"],
    "zero episodes": ["--episodes", "0"],
    "non-numeric episodes": ["--episodes", "ten"],
    "negative first seed": ["--first-seed", "-1"],
    "zero jobs": ["--jobs", "0"],
    "gamma 0": ["--gamma", "0"],
    "gamma 1.5": ["--gamma", "1.5"],
    "gamma negative": ["--gamma", "-0.5"],
    "gamma abc": ["--gamma", "abc"],
    "gamma nan": ["--gamma", "nan"],
    "gamma inf": ["--gamma", "inf"],
    "malformed set": ["--set", "tabular.lr"],
    "set without key": ["--set", "=3"],
    "ill-typed set": ["--set", "tabular.lr=abc"],
    "set env.name": ["--set", "env.name=gathering"],
    "unknown option": ["--bogus"],
    "unknown character in layout": ["--set", "env.layout=#S.Z#/#..G#"],
    "ragged layout": ["--set", "env.layout=#S.G/#...#"],
    "layout without reward": ["--set", "env.layout=#####/#S..#/#####"],
    "missing layout file": ["--set", "env.layout=/nonexistent/dir/layout.txt"],
    "slip_prob 2": ["--set", "env.slip_prob=2"],
    # Nonsensical numbers in the config must be usage errors too, not crashes or NaN output.
    "zero training episodes via --set": ["--set", "tabular.episodes=0"],
    "negative seed via --set": ["--set", "seed=-1"],
    "zero eval_every": ["--set", "tabular.eval_every=0"],
    "zero eval_episodes": ["--set", "tabular.eval_episodes=0"],
    "zero final_window": ["--set", "tabular.final_window=0"],
    # ta fails at once here; mc/lvs would loop forever: a negative horizon removes the limit.
    "negative horizon": ["--method", "ta", "--set", "env.horizon=-1"],
}


@pytest.mark.parametrize("bad", list(BAD_ARGS.values()), ids=list(BAD_ARGS))
def test_bad_tabular_input(run_cli, tmp_path, bad):
    base = tabular_args(tmp_path, "--method", "mc", "--seeds", "1", "--set", "tabular.episodes=20")
    assert_usage_error(*run_cli([*base, *bad]))


@pytest.mark.parametrize(
    "argv", [[], ["nosuch"], ["envs", "--bogus"]], ids=["no command", "bad command", "envs opt"]
)
def test_bad_command(run_cli, argv):
    assert_usage_error(*run_cli(argv))


def test_unknown_config_key_suggests(run_cli, tmp_path):
    code, out, err = run_cli(tabular_args(tmp_path, "--set", "tabular.lrr=0.1"))
    assert_usage_error(code, out, err)
    assert "did you mean 'tabular.lr'" in err


def test_missing_config_file(run_cli, tmp_path):
    code, out, err = run_cli(tabular_args(tmp_path, "--config", str(tmp_path / "none.yaml")))
    assert_usage_error(code, out, err)
    assert "cannot read config file" in err


def test_unreadable_config_file(run_cli, tmp_path):
    folder = tmp_path / "a_folder.yaml"
    folder.mkdir()
    code, out, err = run_cli(tabular_args(tmp_path, "--config", str(folder)))
    assert_usage_error(code, out, err)
    assert "cannot read config file" in err


@pytest.mark.parametrize(
    "text, message",
    [
        ("tabular: [1, 2\n", "invalid YAML"),
        ("- 1\n- 2\n", "must hold a mapping"),
        ("tabular:\n  lrr: 0.1\n", "did you mean"),
    ],
    ids=["invalid yaml", "list", "unknown key"],
)
def test_bad_config_file(run_cli, tmp_path, text, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    code, out, err = run_cli(tabular_args(tmp_path, "--config", str(path)))
    assert_usage_error(code, out, err)
    assert message in err


def test_bad_input_creates_no_run_folder(run_cli, tmp_path):
    assert_usage_error(*run_cli(tabular_args(tmp_path, "--set", "env.layout=#S..#")))
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "bad",
    [
        ["--set", "env.layout=#S..#"],  # the world rejects the layout when it starts
        pytest.param(
            ["--device", "cuda"],
            marks=pytest.mark.skipif(torch.cuda.is_available(), reason="a CUDA device exists"),
        ),
    ],
)
def test_train_stopped_by_bad_input_leaves_no_run_folder(run_cli, tmp_path, bad):
    argv = ["train", "--env", "cliff", "--size", "tiny", "--quiet", "--steps", "50"]
    assert_usage_error(*run_cli([*argv, "--logdir", str(tmp_path / "logs"), *bad]))
    assert not (tmp_path / "logs").exists() or list((tmp_path / "logs").iterdir()) == []


def test_envs_check_json(run_cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = ["envs", "--check", "--env", "cliff", "youbot", "--seeds", "2", "--speed-steps", "50"]
    code, out, err = run_cli([*argv, "--frames", str(tmp_path / "frames"), "--json"])
    assert code == 0, err
    rows = json.loads(out)
    assert [r["env"] for r in rows] == ["cliff", "youbot"]
    for r in rows:
        assert {"env", "scripted_return", "max_return", "steps_per_s"} <= set(r)
        assert r["scripted_return"] == r["max_return"] and r["steps_per_s"] > 0
        assert (tmp_path / "frames" / f"{r['env']}.png").is_file()
    code, _, err = run_cli(["envs", "--check", "--env", "nope"])
    assert code == 2 and "unknown world" in err


def test_bench_of_a_size_from_the_package(run_cli):
    """``bench`` runs from dreamer_lvs.bench (no benchmarks package): one JSON row."""
    code, out, err = run_cli(
        ["bench", "--size", "tiny", "--updates", "2", "--threads", "1", "--json"]
    )
    assert code == 0, err
    row = json.loads(out)
    assert row["size"] == "tiny" and row["updates_per_s"] > 0 and row["flops_per_update"] > 0


def test_a_command_started_with_sigint_ignored_can_still_be_interrupted(capsys):
    import signal

    from dreamer_lvs import cli

    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)  # as `cmd &` in a script
    try:
        assert cli.main(["envs"]) == 0
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, previous)
    capsys.readouterr()
