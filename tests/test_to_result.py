"""The time-to-result benchmark, independent seed streams and the live progress rates."""

from __future__ import annotations

import json

import pytest

from dreamer_lvs import to_result
from dreamer_lvs.seeding import CONFIRMATION, EVALUATION, TRAIN_EPISODE, stream_seed
from dreamer_lvs.trainer import Speed

# A model and loop that train in seconds (the tiny size as overrides: --to-result runs the
# world preset, which --set adjusts).
TINY_SET = [
    "model.deter=32",
    "model.hidden=32",
    "model.stoch=4",
    "model.classes=4",
    "model.units=32",
    "model.cnn_depth=4",
    "env.image_size=16",
    "train.batch=4",
    "train.length=8",
    "train.train_ratio=16",
    "train.prefill=40",
    "train.steps=120",
    "train.eval_every=40",
    "record.every=0",
    "train.threads=1",
]


def to_result_args(*extra: str) -> list[str]:
    args = ["bench", "--to-result", "--env", "cliff", "--method", "lvs"]
    for item in TINY_SET:
        args += ["--set", item]
    return [*args, *extra]


def test_seed_streams_of_neighbouring_run_seeds_are_disjoint():
    for stream in (TRAIN_EPISODE, EVALUATION, CONFIRMATION):
        a = {stream_seed(0, stream, k) for k in range(2000)}
        b = {stream_seed(1, stream, k) for k in range(2000)}
        assert len(a) == 2000 and not a & b
    # a function of the run seed alone: the same for every method at that seed
    assert stream_seed(7, EVALUATION, 3) == stream_seed(7, EVALUATION, 3)
    assert stream_seed(7, EVALUATION, 3) != stream_seed(7, CONFIRMATION, 3)


def test_training_and_evaluation_episodes_of_two_run_seeds_are_disjoint(tmp_path):
    from dreamer_lvs.config import load_config, train_presets
    from dreamer_lvs.trainer import Trainer

    seen = {}
    for seed in (0, 1):
        sets = [*TINY_SET, "train.eval_episodes=2", f"seed={seed}", "env.obs=pixels"]
        cfg = load_config(train_presets("cliff"), sets)
        trainer = Trainer(cfg, tmp_path / str(seed), progress=False)
        for name in ("env", "eval_env"):
            env, calls = getattr(trainer, name), []
            reset = env.reset

            def spy(*args, _reset=reset, _calls=calls, **kwargs):
                _calls.append(kwargs.get("seed"))
                return _reset(*args, **kwargs)

            env.reset = spy
            seen[seed, name] = calls
        trainer.run()
    train0, train1 = set(seen[0, "env"]), set(seen[1, "env"])
    assert len(train0) >= 2 and not train0 & train1  # seed + episode index would overlap
    assert not set(seen[0, "eval_env"]) & set(seen[1, "eval_env"])


def test_solved_at_the_first_confirmation(run_cli, tmp_path):
    out = tmp_path / "tr.json"
    code, stdout, _ = run_cli(
        to_result_args("--threshold", "0", "--seeds", "1", "--json", "--out", str(out))
    )
    assert code == 0
    (row,) = json.loads(stdout)["results"]
    assert set(row) == set(to_result.RESULT_KEYS)
    assert row["solved"] is True and row["threshold"] == 0
    assert row["env_steps"] == 40  # stopped at the first evaluation, confirmed there
    assert row["confirm_mean"] is not None and row["wall_s"] > 0
    assert row["precision"] == "fp32" and row["device"] == "cpu"
    saved = json.loads(out.read_text())
    (full,) = saved["results"]
    assert full["stopped_by"] == "confirmation"
    assert full["confirmations"][0]["confirm_mean"] >= 0
    assert full["evals"][0]["confirm_mean"] == full["confirm_mean"]
    assert saved["summary"] == {"seeds": 1, "solved": 1, "median_wall_s": full["wall_s"]}


@pytest.mark.slow
def test_unreachable_threshold_trains_to_the_budget(run_cli, tmp_path):
    out = tmp_path / "tr.json"
    code, stdout, _ = run_cli(
        to_result_args("--threshold", "5", "--out", str(out), "--seeds", "2", "--jobs", "2")
    )
    assert code == 0
    results = json.loads(out.read_text())["results"]
    assert [r["seed"] for r in results] == [0, 1]
    for r in results:
        assert r["solved"] is False and r["confirm_mean"] is None
        assert r["stopped_by"] == "steps" and r["env_steps"] == 120
        # the periodic evaluations, then the final one at the budget
        assert [(e["env_step"], e["final"]) for e in r["evals"]] == [
            (40, False),
            (80, False),
            (120, False),
            (120, True),
        ]
    assert "0/2 solved, median wall -" in stdout
    assert "| cliff | lvs | 1 | no |" in stdout


@pytest.mark.slow
def test_limit_stops_a_seed(run_cli, tmp_path):
    out = tmp_path / "tr.json"
    extra = ["--set", "train.steps=100000", "--threshold", "5", "--limit", "12"]
    code, _, _ = run_cli(to_result_args(*extra, "--seeds", "1", "--out", str(out)))
    assert code == 0
    (r,) = json.loads(out.read_text())["results"]
    assert r["stopped_by"] == "limit" and not r["solved"]
    assert r["env_steps"] < 100000 and r["wall_s"] < 60


def test_failed_confirmation_keeps_training(monkeypatch, tmp_path):
    from dreamer_lvs import trainer as trainer_module
    from dreamer_lvs.config import load_config, train_presets
    from dreamer_lvs.trainer import Trainer

    # every evaluation reaches the threshold 0; the first confirmation misses it
    confirmed = iter([-1.0, 0.0])
    calls = []

    def fake_episodes(agent, env, episodes, seed):
        calls.append((episodes, seed))
        return [{"return": next(confirmed)}] * episodes

    monkeypatch.setattr(trainer_module, "run_episodes", fake_episodes)
    sets = [*TINY_SET, "env.obs=pixels", "train.solve_at=0", "train.confirm_episodes=7"]
    trainer = Trainer(load_config(train_presets("cliff"), sets), tmp_path, progress=False)
    results = trainer.run()
    assert results["solved"] is True and results["completed"] is True
    assert results["env_steps"] == 80  # went on past the failed confirmation at 40
    assert [c["confirm_mean"] for c in results["confirmations"]] == [-1.0, 0.0]
    assert [n for n, _ in calls] == [7, 7] and calls[0][1] != calls[1][1]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["bench", "--to-result"], "--to-result needs --env"),
        (["bench", "--to-result", "--env", "moon"], "moon"),
        (["bench", "--to-result", "--env", "cliff", "--method", "x"], "unknown method"),
        (["bench", "--to-result", "--env", "cliff", "--limit", "0"], "--limit"),
        (["bench", "--to-result", "--env", "cliff", "--set", "seed=3"], "--first-seed"),
        (["bench", "--to-result", "--env", "cliff", "--set", "train.nope=1"], "train.nope"),
    ],
)
def test_bad_to_result_input(run_cli, tmp_path, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    code, _, err = run_cli(argv)
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and message in err
    assert list(tmp_path.iterdir()) == []


def test_cpu_description_names_the_model_and_cores():
    text = to_result.cpu_description()
    assert "cores)" in text and text.split(" (")[0]


def test_summary_median_counts_unsolved_as_never():
    rows = [{"solved": True, "wall_s": 10.0}, {"solved": False, "wall_s": 5.0}]
    assert to_result.summary(rows)["median_wall_s"] is None
    rows.append({"solved": True, "wall_s": 30.0})
    assert to_result.summary(rows) == {"seeds": 3, "solved": 2, "median_wall_s": 30.0}


def test_speed_rates_follow_the_window_and_skip_the_prefill():
    speed = Speed(0.0, 0, 0, window=10.0)
    for k in range(1, 11):  # prefill: 100 steps/s, no updates
        speed.add(k * 0.1, k * 10, 0)
    for k in range(1, 21):  # training: 10 steps/s, 2 updates/s
        speed.add(1.0 + k, 100 + 10 * k, 2 * k)
    steps, updates = speed.rates()
    assert steps == pytest.approx(10.0) and updates == pytest.approx(2.0)
    assert speed.trained_rate(prefill=100) == pytest.approx(10.0)


def test_a_solved_run_stays_solved_on_resume(tmp_path):
    from dreamer_lvs.config import load_config, train_presets
    from dreamer_lvs.trainer import Trainer

    sets = [*TINY_SET, "env.obs=pixels", "train.solve_at=0", "train.confirm_episodes=2"]
    first = Trainer(load_config(train_presets("cliff"), sets), tmp_path, progress=False).run()
    assert first["solved"] and first["env_steps"] == 40
    more = load_config(train_presets("cliff"), [*sets, "train.steps=400"])
    again = Trainer(more, tmp_path, resume=True, progress=False).run()
    assert again["solved"] and again["env_steps"] == 40 and again["updates"] == first["updates"]
