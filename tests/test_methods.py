"""The three Dreamer-family methods end to end at the tiny size, time-awareness's
observation and terminal timeout, and the trap / revisit figures of evaluations."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from helpers import load_script
from test_train import TINY, _home  # noqa: F401 (autouse fixture)
from test_train import train as train_run

from dreamer_lvs.config import load_config
from dreamer_lvs.envs import TimeAware, make_env
from dreamer_lvs.logger import read_jsonl


def train(run_cli, logdir, *extra):
    return train_run(run_cli, logdir, *extra)[0]


@pytest.mark.parametrize(
    "method,obs,extra",
    [
        ("lvs", "pixels", []),
        ("lvs", "vector", ["--set", "lvs.revisit=off"]),
        ("lvs", "vector", ["--set", "lvs.revisit=distance", "--set", "lvs.threshold=0.1"]),
        ("lvs", "pixels", ["--set", "lvs.source=replay", "--set", "lvs.revisit=oracle"]),
        ("lvs", "pixels", ["--set", "lvs.revisit=embed", "--set", "lvs.threshold=0.01"]),
        ("lvs", "vector", ["--set", "lvs.act=actor"]),
        ("lvs", "vector", ["--set", "lvs.source=imagination", "--set", "lvs.act=actor"]),
        ("lvs", "vector", ["--set", "lvs.source=imagination", "--set", "lvs.lv_prior=0"]),
        (
            "lvs",
            "vector",
            ["--set", "lvs.prior_at=self_loop", "--set", "lvs.lv_prior=1"]
            + ["--set", "train.recent=0.5", "--set", "train.recent_steps=100"],
        ),
        ("lvs", "pixels", ["--set", "lvs.source=imagination", "--set", "lvs.prior_at=self_loop"]),
        ("ta", "pixels", []),
        ("ta", "vector", []),
    ],
)
def test_each_method_runs_end_to_end(run_cli, tmp_path, method, obs, extra):
    run_dir = train(
        run_cli, tmp_path / "logs", "--method", method, "--obs", obs, "--steps", "120", *extra
    )
    assert run_dir.name.startswith(f"cliff__{method}__0__")
    results = json.loads((run_dir / "results.json").read_text())
    assert results["method"] == method and results["completed"] and results["updates"] > 0
    metrics = [m for m in read_jsonl(run_dir / "metrics.jsonl") if "loss/critic" in m]
    assert metrics and all(np.isfinite(m["loss/critic"]) for m in metrics)
    evals = read_jsonl(run_dir / "evals.jsonl")
    assert evals
    last = evals[-1]
    assert 0.0 <= last["cycle_rate"] <= 1.0
    assert last["revisit_pairs"] is not None
    if method == "lvs":
        assert isinstance(last["trap_states"], int)
        assert len(last["start_q_rv"]) == len(last["start_q_lv"]) == 4
        assert "q_lv" in metrics[-1] and "last_visit_fraction" in metrics[-1]
        if "lvs.revisit=off" in extra:
            assert metrics[-1]["last_visit_fraction"] == 1.0
    else:
        assert last["trap_states"] is None  # ta's policy depends on the time
        assert isinstance(last["start_v"], float)


def test_lvs_exploration_follows_its_schedule_in_training(run_cli, tmp_path):
    run_dir = train(
        run_cli, tmp_path / "logs", "--method", "lvs", "--obs", "vector", "--steps", "120",
        "--set", "lvs.explore=0.5", "--set", "lvs.explore_final=0.1",
        "--set", "lvs.explore_steps=100", "--set", "train.log_every=10",
    )  # fmt: skip
    logged = {m["env_step"]: m["explore"] for m in read_jsonl(run_dir / "metrics.jsonl")}
    assert logged, "no metrics"
    for step, rate in logged.items():  # set before the step's action: step - 1 steps done
        assert rate == pytest.approx(0.5 - 0.4 * min(1.0, (step - 1) / 100)), step


def test_ta_appends_the_time_and_ends_at_the_horizon():
    cfg = load_config(
        overrides=["train.method=ta", "env.obs=pixels", "env.image_size=16", "env.horizon=4"]
    )
    env = make_env(cfg)
    assert isinstance(env, TimeAware)
    assert env.observation_space.shape == (16, 16, 4)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (16, 16, 4) and (obs[..., 3] == 0).all()
    env.unwrapped.state = (1, 1)  # far from the cliff: walk up against the wall
    seen = []
    for _ in range(4):
        obs, _, terminated, truncated, _ = env.step(1)
        seen.append(float(obs[..., 3].mean()))
    np.testing.assert_allclose(seen, [63.75, 127.5, 191.25, 255.0], atol=1 / 256)
    assert truncated and not terminated
    vec = make_env(load_config(overrides=["train.method=ta", "env.horizon=4"]))
    obs, _ = vec.reset(seed=0)
    assert obs.shape == (3,) and obs[-1] == 0.0
    obs, *_ = vec.step(1)
    assert obs[-1] == pytest.approx(0.25)
    plain = make_env(load_config(overrides=["env.obs=pixels", "env.image_size=16"]))
    assert plain.observation_space.shape == (16, 16, 3)


def test_ta_records_timeouts_as_terminal_and_dreamer_does_not(run_cli, tmp_path):
    flags = ["--obs", "vector", "--steps", "120", "--set", "env.horizon=10"]
    for method, expect in (("ta", True), ("dreamer", False)):
        run_dir = train(run_cli, tmp_path / method, "--method", method, *flags)
        chunks = [np.load(p) for p in sorted((run_dir / "replay").glob("chunk-*.npz"))]
        data = {
            k: np.concatenate([c[k] for c in chunks]) for k in ("is_last", "reward", "is_terminal")
        }
        ends = data["is_terminal"][data["is_last"]]  # one per finished episode, in order
        episodes = read_jsonl(run_dir / "episodes.jsonl")
        assert len(ends) == len(episodes)
        timeout = np.array([not e["terminated"] for e in episodes])
        assert timeout.any(), "some tiny-run episode must hit the time limit"
        assert (ends[timeout] == expect).all()
        assert ends[~timeout].all()  # true ends are terminal for both


def test_eval_json_reports_traps_and_cycles(run_cli, tmp_path):
    run_dir = train(
        run_cli, tmp_path / "logs", "--method", "lvs", "--obs", "vector", "--steps", "100"
    )
    code, out, err = run_cli(["eval", str(run_dir), "--episodes", "3", "--json"])
    assert code == 0, err
    result = json.loads(out)
    assert isinstance(result["trap_states"], int) and result["trap_states"] >= 0
    assert 0 <= result["trap_states_held"] <= result["trap_states"]
    assert 0.0 <= result["cycle_rate"] <= 1.0
    assert set(result["start_values"]) == {"q_rv", "q_lv"}


def test_greedy_grid_policy_covers_every_state(tmp_path):
    from dreamer_lvs.evaluation import greedy_grid_policy
    from dreamer_lvs.trainer import build_agent

    cfg = load_config(
        [Path(__file__).parents[1] / "configs" / "size" / "tiny.yaml"],
        ["env.obs=pixels", "env.image_size=16", "train.method=lvs"],
    )
    torch.manual_seed(0)
    env = make_env(cfg)
    agent = build_agent(cfg, env, torch.device("cpu"))
    policy = greedy_grid_policy(agent, env)
    model = env.unwrapped.model()
    assert policy.shape == (model.num_states,)
    assert set(policy.tolist()) <= {0, 1, 2, 3}


def tiny_vector_agent(method: str):
    """A seeded untrained ``tiny`` agent on Cliff vector observations, in eval mode, with
    the exact model and every state's observation ``{"vector": (S, D)}``."""
    from dreamer_lvs.trainer import build_agent

    cfg = load_config(
        [Path(__file__).parents[1] / "configs" / "size" / "tiny.yaml"],
        ["env.obs=vector", f"train.method={method}"],
    )
    torch.manual_seed(0)
    env = make_env(cfg)
    agent = build_agent(cfg, env, torch.device("cpu"))
    agent.eval()
    base, model = env.unwrapped, env.unwrapped.model()
    obs = {"vector": np.stack([base.observe(s) for s in model.states]).astype(np.float32)}
    return agent, model, obs


@pytest.mark.parametrize("method", ["dreamer", "lvs"])
def test_greedy_actions_along_paths_match_the_acting_loop(method):
    """The trap analysis reads each state's action after a path from the start, with the
    model state the acting loop would have there."""
    agent, model, obs = tiny_vector_agent(method)
    rng = np.random.default_rng(0)
    paths = rng.integers(0, model.num_states, (5, 4))  # (N, T+1): any state sequences
    actions = rng.integers(0, 4, (5, 3))
    ends = np.array([0, 1, 2, 3, 3])
    got = agent.greedy_actions_along(obs, paths, actions, ends)
    for n in range(5):
        carry = agent.initial_carry()
        for t in range(ends[n] + 1):
            action, _, (state, _) = agent.act(
                {"vector": obs["vector"][paths[n, t]]}, t == 0, carry, greedy=True
            )
            if t < ends[n]:  # the path's action, not the agent's, led to the next state
                forced = torch.nn.functional.one_hot(torch.tensor([actions[n, t]]), 4).float()
                carry = (state, forced)
        assert got[n] == action, n


def test_greedy_step_goes_on_from_the_path_ends_as_the_acting_loop():
    """The held-trap check continues the paths' model states one step at a time."""
    agent, model, obs = tiny_vector_agent("lvs")
    rng = np.random.default_rng(1)
    paths, actions = rng.integers(0, model.num_states, (4, 3)), rng.integers(0, 4, (4, 2))
    ends = np.array([0, 1, 2, 2])
    embed = agent.encode_batch(obs)
    state, first = agent.greedy_states_along(embed, paths, actions, ends)
    assert (first == agent.greedy_actions_along(obs, paths, actions, ends)).all()
    rows, nxt = np.array([3, 0, 0]), rng.integers(0, model.num_states, 3)
    state = {k: v[torch.as_tensor(rows)] for k, v in state.items()}
    _, got = agent.greedy_step(state, first[rows], embed[torch.as_tensor(nxt)])
    for n, r in enumerate(rows):
        carry = agent.initial_carry()
        for t in range(ends[r] + 1):
            action, model_action, (state_t, _) = agent.act(
                {"vector": obs["vector"][paths[r, t]]}, t == 0, carry, greedy=True
            )
            forced = actions[r, t] if t < ends[r] else action  # the path's action, then its own
            carry = (state_t, torch.nn.functional.one_hot(torch.tensor([forced]), 4).float())
        action, *_ = agent.act({"vector": obs["vector"][nxt[n]]}, False, carry, greedy=True)
        assert got[n] == action, n


@pytest.mark.parametrize("act,trained", [("q", False), ("actor", True)])
def test_acting_on_q_trains_no_actor(run_cli, tmp_path, act, trained):
    from dreamer_lvs.checkpoint import FILENAME, load_checkpoint

    run_dir = train(
        run_cli, tmp_path / "logs", "--method", "lvs", "--obs", "vector", "--steps", "80",
        "--set", f"lvs.act={act}",
    )  # fmt: skip
    data = load_checkpoint(run_dir / FILENAME)
    assert bool(data["optimisers"]["actor"]["state"]) == trained
    assert data["optimisers"]["critic"]["state"]  # the critic learns either way
    metrics = read_jsonl(run_dir / "metrics.jsonl")
    assert any("loss/critic" in m for m in metrics)
    assert any("loss/actor" in m for m in metrics) == trained


@pytest.mark.parametrize("mode", ["oracle", "embed"])
def test_real_step_revisits_need_replayed_windows(run_cli, tmp_path, mode):
    code, _, err = run_cli(
        ["train", "--env", "cliff", "--method", "lvs", "--logdir", str(tmp_path / "logs"),
         *TINY, "--set", f"lvs.revisit={mode}", "--set", "lvs.source=imagination"]
    )  # fmt: skip
    assert code == 2 and "lvs.source=replay" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "logs").exists()


def test_oracle_run_stores_revisit_keys_in_replay(run_cli, tmp_path):
    run_dir = train(
        run_cli, tmp_path / "logs", "--method", "lvs", "--obs", "vector", "--steps", "80",
        "--set", "lvs.revisit=oracle",
    )  # fmt: skip
    chunk = np.load(sorted((run_dir / "replay").glob("chunk-*.npz"))[0])
    assert chunk["revisit"].dtype == np.int64 and len(np.unique(chunk["revisit"])) > 1


def test_revisit_detector_benchmark_scores_every_setting(run_cli, tmp_path):
    detector = load_script("revisit_detector")

    run_dir = train(
        run_cli, tmp_path / "logs", "--method", "lvs", "--obs", "pixels", "--steps", "60"
    )
    rows = detector.score(run_dir, sampled=1, greedy=1)
    assert [(r["mode"], r["threshold"]) for r in rows] == detector.SETTINGS
    for r in rows:
        assert r["true_pairs"] >= 0 and r["predicted_pairs"] >= 0
        for key in ("precision", "recall"):
            assert r[key] is None or 0.0 <= r[key] <= 1.0
    # a looser threshold never predicts fewer pairs
    for mode in ("code", "embed"):
        counts = [r["predicted_pairs"] for r in rows if r["mode"] == mode]
        assert counts == sorted(counts)
