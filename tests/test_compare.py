"""``dreamer-lvs compare`` and ``report``: the report maths on synthetic run folders, the
local backend with tiny runs, resume, the Ray backend on a local Ray instance, bad input."""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import io
import json
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest

from dreamer_lvs import cli, compare, report, tabular
from dreamer_lvs.checkpoint import load_checkpoint
from dreamer_lvs.config import load_config, resolve_config, save_config
from dreamer_lvs.io import atomic_write_json
from dreamer_lvs.logger import read_jsonl

TINY = [
    "--size",
    "tiny",
    "--obs",
    "vector",
    "--seeds",
    "1",
    "--threads",
    "1",
    "--quiet",
    "--set",
    "train.prefill=30",
    "--set",
    "train.eval_every=30",
    "--set",
    "train.log_every=20",
]
REPORT_FILES = {"report.md", "report.json", "evals.csv", "cv.png", "curves.png", "traps.png"}


@pytest.fixture(autouse=True)
def _home(tmp_path, monkeypatch):
    """HOME, XDG folders and Ray's temp folder (short: Ray's socket paths are limited)
    where rerun and ray may write."""
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    ray_tmp = tempfile.mkdtemp(prefix="ray", dir="/tmp")
    monkeypatch.setenv("RAY_TMPDIR", ray_tmp)
    monkeypatch.chdir(tmp_path)
    yield
    shutil.rmtree(ray_tmp, ignore_errors=True)


def assert_usage_error(code: int, out: str, err: str) -> None:
    assert code == 2, (code, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].strip(), err
    assert "Traceback" not in err


# ------------------------------------------------------------ synthetic run folders


def fake_run(
    out: Path,
    method: str,
    seed: int,
    returns: list[list[float]],
    gamma: float = 1.0,
    env: str = "cliff",
    state: str = "done",
    traps: list[bool | None] | None = None,
    held: list[int] | None = None,
    every: int = 100,
    window: int = 100,
) -> Path:
    """A Dreamer run folder as compare leaves it: one evaluation per list in ``returns``."""
    run_dir = compare.run_path(out, env, "dreamer", method, gamma, seed)
    run_dir.mkdir(parents=True)
    identity = {"env": env, "family": "dreamer", "method": method, "gamma": gamma, "seed": seed}
    error = "RuntimeError: boom" if state == "failed" else None
    atomic_write_json(run_dir / "run.json", {**identity, "state": state, "error": error})
    save_config(load_config([], [f"train.final_window={window}"]), run_dir / "config.yaml")
    traps = traps if traps is not None else [False] * len(returns)
    with open(run_dir / "evals.jsonl", "w") as f:
        for k, (rets, trap) in enumerate(zip(returns, traps, strict=True)):
            record = {"env_step": (k + 1) * every, "mean_return": float(np.mean(rets))}
            if held is not None:
                record["trap_states_held"] = held[k]
            f.write(json.dumps({**record, "returns": rets, "trap": trap}) + "\n")
    with open(run_dir / "episodes.jsonl", "w") as f:
        for k in range(5):
            f.write(json.dumps({"episode": k + 1, "return": float(k)}) + "\n")
    if state == "done":
        atomic_write_json(run_dir / "results.json", {"completed": True, "env_steps": 1500})
    return run_dir


def test_report_maths_on_synthetic_runs(tmp_path):
    out = tmp_path / "cmp"
    # 15 evaluations of 10 episodes: the last 100 episodes are the last 10 evaluations.
    early, late = [[0.0] * 10] * 5, [[1.0] * 10] * 10
    fake_run(out, "lvs", 0, early + late)
    fake_run(out, "lvs", 1, early + [[1.0] * 5 + [0.0] * 5] * 10)
    fake_run(out, "lvs", 2, early + [[1.0] * 8 + [0.0] * 2] * 10, traps=[True] + [False] * 14)
    fake_run(out, "lvs", 3, early + late, state="failed")  # never averaged, counted
    # dreamer: one run with a short window (20 episodes), one still running, one absent.
    fake_run(out, "dreamer", 0, [[0.0] * 10] * 3 + [[0.5] * 10] * 2, window=20)
    running = fake_run(out, "dreamer", 1, [[1.0] * 10], state="running")
    assert running.is_dir()
    absent = {"env": "cliff", "family": "dreamer", "method": "dreamer", "gamma": 1.0, "seed": 2}
    atomic_write_json(
        out / "compare.json", {"jobs": [{"name": "cliff/dreamer/gamma1/seed2", **absent}]}
    )

    data = report.build_report(out)
    rows = {r["method"]: r for r in data["table"]}
    assert [r["method"] for r in data["table"]] == ["dreamer", "lvs"]  # paper order
    lvs = rows["lvs"]
    finals = np.array([1.0, 0.5, 0.8])
    assert lvs["seeds"] == 3 and lvs["expected"] == 4
    assert lvs["failed"] == 1 and lvs["missing"] == 0
    assert lvs["failed_runs"] == [{"run": "cliff/lvs/gamma1/seed3", "error": "RuntimeError: boom"}]
    assert lvs["final_mean"] == pytest.approx(finals.mean())
    assert lvs["final_std"] == pytest.approx(finals.std())  # population std (ddof 0)
    assert lvs["cv"] == pytest.approx(finals.std() / finals.mean())
    assert [p["final"] for p in lvs["per_seed"]] == pytest.approx(finals)
    assert lvs["paper_mean"] == 1.00 and lvs["paper_std"] == 0.00
    dreamer = rows["dreamer"]
    assert dreamer["seeds"] == 1 and dreamer["missing"] == 2 and dreamer["failed"] == 0
    assert dreamer["final_mean"] == pytest.approx(0.5)  # last 20 episodes only
    assert dreamer["missing_runs"] == ["cliff/dreamer/gamma1/seed1", "cliff/dreamer/gamma1/seed2"]
    assert dreamer["paper_mean"] == 0.69
    assert data["runs"] == {"done": 4, "failed": 1, "missing": 2}

    (curve,) = [c for c in data["curves"] if c["method"] == "lvs"]
    assert curve["x"] == [100 * k for k in range(1, 16)]
    assert curve["mean"][-1] == pytest.approx(np.mean([1.0, 0.5, 0.8]))
    assert curve["std"][-1] == pytest.approx(np.std([1.0, 0.5, 0.8]))
    assert curve["n"] == [3] * 15  # the failed seed is not in the curve
    (traps,) = [t for t in data["traps"] if t["method"] == "lvs"]
    assert traps["trapped"][:2] == [1, 0] and traps["seeds"][0] == 3
    assert data["gamma_sweep"] == []


def test_report_marks_final_traps_with_their_held_count(tmp_path):
    out = tmp_path / "cmp"
    rets = [[1.0] * 10] * 10
    fake_run(out, "lvs", 0, rets, traps=[False] * 9 + [True])  # before trap_states_held
    fake_run(out, "lvs", 1, rets, traps=[False] * 9 + [True], held=[0] * 10)  # a detour
    fake_run(out, "lvs", 2, rets, traps=[True] * 10, held=[2] * 10)
    fake_run(out, "lvs", 3, rets, held=[0] * 10)
    data = report.build_report(out)
    (row,) = data["table"]
    assert [p["final_trap_states_held"] for p in row["per_seed"]] == [None, 0, 2, 0]
    assert row["final_trap_seeds"] == 3
    text = report.render_markdown(data)
    assert "0:1.00* 1:1.00*(h0) 2:1.00*(h2) 3:1.00\n" in text


def test_report_files_and_schema(run_cli, tmp_path):
    out = tmp_path / "cmp"
    for gamma in (0.9, 1.0):
        for seed in (0, 1):
            fake_run(out, "dreamer", seed, [[seed * 0.5 + gamma] * 10] * 3, gamma=gamma)
    fake_run(out, "ta", 0, [[1.0] * 10], state="failed")  # a row with no finished seed
    code, stdout, err = run_cli(["report", str(out)])
    assert code == 0, err
    assert stdout.strip().splitlines()[-1] == str(out / "report.md")
    assert REPORT_FILES | {"gamma.png"} <= {p.name for p in out.iterdir()}
    data = json.loads((out / "report.json").read_text())
    keys = {"env", "method", "gamma", "seeds", "final_mean", "final_std", "cv", "failed"}
    for row in data["table"]:
        assert keys <= set(row)
    ta = [r for r in data["table"] if r["method"] == "ta"][0]
    assert ta["seeds"] == 0 and ta["final_mean"] is None and ta["failed"] == 1
    (sweep,) = data["gamma_sweep"]
    assert sweep["gamma"] == [0.9, 1.0]
    assert sweep["final_mean"] == pytest.approx([1.15, 1.25])
    rows = list(csv.DictReader((out / "evals.csv").open()))
    assert set(rows[0]) == set(report.EVAL_COLUMNS)
    mine = [r for r in rows if r["method"] == "dreamer" and r["gamma"] == "0.9"]
    assert len(mine) == 2 * 3 and {r["seed"] for r in mine} == {"0", "1"}
    text = (out / "report.md").read_text()
    assert "| cliff | dreamer | 0.9 | 2/2 | 1.150 +- 0.250 |" in text
    assert "0.69 +- 0.46" in text and "cliff/ta/gamma1/seed0" in text


def test_spread_unequal_lengths():
    curve = report.spread([[10, 20, 30], [10, 20]], [[1.0, 2.0, 3.0], [3.0, 4.0]])
    assert curve == {
        "x": [10, 20, 30],
        "mean": [2.0, 3.0, 3.0],
        "std": [1.0, 1.0, 0.0],
        "n": [2, 2, 1],
    }


# ----------------------------------------------------------- tiny runs, both backends


def tiny_compare(run_cli, out: Path, *extra: str) -> tuple[int, str, str]:
    argv = ["compare", "--env", "cliff", "--methods", "dreamer,lvs", "--out", str(out)]
    return run_cli([*argv, *TINY, *extra])


def lvs_dir(out: Path) -> Path:
    return compare.run_path(out, "cliff", "dreamer", "lvs", 1.0, 0)


def corrupt_checkpoint(out: Path) -> Path:
    """A garbage checkpoint in the lvs run folder: its resume fails on every attempt."""
    run_dir = lvs_dir(out)
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "checkpoint.pt").write_bytes(b"not a checkpoint")
    return run_dir


def layout(out: Path) -> set[str]:
    """Relative paths under ``out`` (TensorBoard event files are named by host and time)."""
    return {
        p.relative_to(out).as_posix()
        for p in out.rglob("*")
        if "tensorboard" not in p.parts or p.is_dir()
    }


def check_first_call(out: Path, code: int, stdout: str) -> dict:
    assert code == 1  # one run failed after its retry
    assert Path(stdout.strip().splitlines()[-1]).name == "report.md"
    assert "2 runs: 0 already finished, 1 done, 0 interrupted, 1 failed" in stdout
    done = compare.run_path(out, "cliff", "dreamer", "dreamer", 1.0, 0)
    assert json.loads((done / "results.json").read_text())["env_steps"] == 60
    failed = json.loads((lvs_dir(out) / "run.json").read_text())
    assert failed["state"] == "failed" and failed["attempts"] == 2
    assert "corrupted" in failed["error"]
    data = json.loads((out / "report.json").read_text())
    rows = {r["method"]: r for r in data["table"]}
    assert rows["dreamer"]["seeds"] == 1 and rows["dreamer"]["failed"] == 0
    assert rows["lvs"]["seeds"] == 0 and rows["lvs"]["failed"] == 1  # reported, not dropped
    assert {p.name for p in out.iterdir()} >= REPORT_FILES
    return data


@pytest.fixture(scope="module")
def local_base(tmp_path_factory):
    """The local backend (a process pool of 2) on 2 tiny runs, one of them failing; run
    once per module (``cli.main`` with its output captured here)."""
    base = tmp_path_factory.mktemp("compare")
    out = base / "local"
    corrupt_checkpoint(out)
    argv = ["compare", "--env", "cliff", "--methods", "dreamer,lvs", "--out", str(out)]
    argv += [*[a for a in TINY if a != "--quiet"], "--steps", "60", "--jobs", "2"]
    argv += ["--progress-every", "0"]
    stdout, stderr = io.StringIO(), io.StringIO()
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("HOME", str(base / "home"))
        mp.setenv("XDG_CACHE_HOME", str(base / "cache"))
        with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
            code = cli.main(argv)
    return out, code, stdout.getvalue(), stderr.getvalue()


@pytest.fixture
def local_run(local_base, tmp_path):
    """A copy of the module's local comparison folder, for a test to change."""
    base, code, stdout, err = local_base
    out = tmp_path / "local"
    shutil.copytree(base, out)
    return out, code, stdout, err


def test_local_backend_then_resume(run_cli, local_run):
    out, code, stdout, err = local_run
    check_first_call(out, code, stdout)
    dreamer = compare.run_path(out, "cliff", "dreamer", "dreamer", 1.0, 0)
    lvs = lvs_dir(out)
    # Finished runs are skipped: the failed one is retried, the finished one left alone.
    (lvs / "checkpoint.pt").unlink()
    before = (dreamer / "checkpoint.pt").stat().st_mtime_ns
    code, stdout, err = tiny_compare(run_cli, out, "--steps", "60", "--jobs", "1")
    assert code == 0, err
    assert "2 runs: 1 already finished, 1 done" in stdout
    assert (dreamer / "checkpoint.pt").stat().st_mtime_ns == before
    # Unfinished runs (here: more steps asked for) resume from their checkpoints.
    (dreamer / "marker").touch()  # a fresh start would clear the folder
    updates = load_checkpoint(dreamer / "checkpoint.pt")["counters"]["updates"]
    code, stdout, err = tiny_compare(run_cli, out, "--steps", "90", "--jobs", "1")
    assert code == 0, err
    assert "2 runs: 0 already finished, 2 done" in stdout
    assert (dreamer / "marker").exists()
    counters = load_checkpoint(dreamer / "checkpoint.pt")["counters"]
    assert counters["env_steps"] == 90 and counters["updates"] > updates
    steps = [(e["env_step"], e["final"]) for e in read_jsonl(dreamer / "evals.jsonl")]
    # the 60-step run's final evaluation stays; the resumed run ends on one at 90
    assert steps == [(30, False), (60, False), (60, True), (90, False), (90, True)]
    data = json.loads((out / "report.json").read_text())
    assert [(r["method"], r["seeds"], r["failed"]) for r in data["table"]] == [
        ("dreamer", 1, 0),
        ("lvs", 1, 0),
    ]
    calls = json.loads((out / "compare.json").read_text())["calls"]
    assert [c["skipped"] for c in calls] == [0, 1, 0]
    # A folder without its checkpoint (a fresh checkout): one line says the run starts again.
    (dreamer / "checkpoint.pt").unlink()
    code, stdout, err = tiny_compare(run_cli, out, "--steps", "120", "--jobs", "1")
    assert code == 0, err
    warning = "warning: cliff/dreamer/gamma1/seed0 has no checkpoint: its 90 env steps are redone"
    assert err.count("warning:") == 1 and warning in err  # --quiet: no other line; lvs resumed
    assert not (dreamer / "marker").exists()  # cleared, then run from step 0
    steps = [e["env_step"] for e in read_jsonl(dreamer / "evals.jsonl") if not e["final"]]
    assert steps == [30, 60, 90, 120]


def test_a_variant_into_the_same_folder_is_refused(run_cli, local_run):
    """Another --set into a folder holding runs: one line, exit 2, nothing touched (compare
    would otherwise skip or resume runs of the other configuration as if they were its own)."""
    out, *_ = local_run
    dreamer = compare.run_path(out, "cliff", "dreamer", "dreamer", 1.0, 0)
    before = (dreamer / "checkpoint.pt").stat().st_mtime_ns
    code, stdout, err = tiny_compare(run_cli, out, "--set", "train.recent=0.5")
    assert code == 2
    assert err.strip().splitlines() == [
        f"dreamer-lvs: error: run 'cliff/dreamer/gamma1/seed0' in '{out}' was made with another "
        "config (train.recent); use another --out for this variant"
    ]
    assert (dreamer / "checkpoint.pt").stat().st_mtime_ns == before
    sets = ["train.prefill=30", "train.eval_every=30", "train.log_every=20"]
    plan = compare.Plan(
        envs=["cliff"],
        methods=["dreamer"],
        seeds=1,
        size="tiny",
        obs="vector",
        steps=999,
        overrides=sets,
    )
    (job,) = compare.build_jobs(plan, out)
    assert compare.config_mismatch(job) == []  # more steps: a resume, not a variant


def test_keys_a_method_never_reads_do_not_make_a_variant(tmp_path):
    """A Dreamer or TA run whose folder records another ``lvs.tie`` (a key only LVS reads) is
    the same run; the keys its evaluation reads (``lvs.threshold``) and any key of an LVS run
    still refuse the folder."""
    from dreamer_lvs.config import save_config

    def jobs(*sets):
        plan = compare.Plan(
            envs=["cliff"], methods=["dreamer", "ta", "lvs"], seeds=1, size="tiny",
            obs="vector", steps=100, overrides=list(sets),
        )  # fmt: skip
        return {job.method: job for job in compare.build_jobs(plan, tmp_path)}

    for job in jobs("lvs.tie=0").values():
        job.run_dir.mkdir(parents=True)
        save_config(job.cfg, job.run_dir / "config.yaml")
    tie = jobs("lvs.tie=0.05")
    assert compare.config_mismatch(tie["dreamer"]) == []
    assert compare.config_mismatch(tie["ta"]) == []
    assert compare.config_mismatch(tie["lvs"]) == ["lvs.tie"]
    threshold = jobs("lvs.tie=0", "lvs.threshold=0.2")
    assert {m: compare.config_mismatch(j) for m, j in threshold.items()} == {
        "dreamer": ["lvs.threshold"],
        "ta": ["lvs.threshold"],
        "lvs": ["lvs.threshold"],
    }


def test_progress_lines(local_run):
    out, code, stdout, err = local_run
    lines = [line.strip() for line in err.splitlines()]
    assert "queued   cliff/dreamer/gamma1/seed0" in lines
    assert "queued   cliff/lvs/gamma1/seed0" in lines
    assert "running  cliff/dreamer/gamma1/seed0" in lines
    assert any(line.startswith("done     cliff/dreamer/gamma1/seed0  final") for line in lines)
    assert any(line.startswith("failed   cliff/lvs/gamma1/seed0  Checkpoint") for line in lines)
    assert "runs [" in err  # the overall bar, with its ETA


def test_progress_of_a_running_run(tmp_path, capsys):
    plan = compare.Plan(envs=["cliff"], methods=["lvs"], seeds=1, size="tiny", steps=200)
    (job,) = compare.build_jobs(plan, tmp_path)
    job.run_dir.mkdir(parents=True)
    assert compare.progress_of(job) is None
    lines = [json.dumps({"env_step": s}) for s in (20, 40)]
    (job.run_dir / "metrics.jsonl").write_text("\n".join(lines) + '\n{"env_st')  # torn tail
    assert compare.progress_of(job) == (40, 200)
    # No checkpoint (a checkout without the untracked files): the run starts again, at 0.
    fresh = compare.Progress([job], every=0.0)
    assert fresh.bar.initial == 0
    fresh.close()
    # A resumed run: the 40 steps of an earlier call are on the bar from the start but
    # not in its rate (average rate over this call's steps only: the ETA).
    (job.run_dir / "checkpoint.pt").write_bytes(b"resumable")
    progress = compare.Progress([job], every=0.0)
    assert progress.bar.initial == pytest.approx(0.2) and progress.bar.smoothing == 0
    compare.write_status(job, "running", attempts=1)
    progress.poll([job])
    lines.append(json.dumps({"env_step": 80}))
    (job.run_dir / "metrics.jsonl").write_text("\n".join(lines) + "\n")
    progress.poll([job])
    progress.close()
    err = capsys.readouterr().err.splitlines()
    assert "running  cliff/lvs/gamma1/seed0" in err
    assert "running  cliff/lvs/gamma1/seed0  40/200 env steps (20%)" in err
    assert "running  cliff/lvs/gamma1/seed0  80/200 env steps (40%)" in err
    assert progress.bar.n == pytest.approx(0.4)
    meter = progress.bar.format_meter(**{**progress.bar.format_dict, "elapsed": 100})
    assert "<05:00" in meter  # 0.2 runs in 100 s, 0.6 to go: 300 s (not 0.4 in 100 s: 150 s)
    # Stopped with Ctrl-C: the run counts for the steps it did, not as a run done.
    # A run stopped at step 90 after its last record at 80: the bar starts at 90.
    (job.run_dir / "results.json").write_text(json.dumps({"env_steps": 90}))
    again = compare.Progress([job], every=0.0)
    assert again.bar.initial == pytest.approx(0.45)
    again.finished(job, "interrupted")
    assert again.bar.n == pytest.approx(0.45)
    again.finished(job, "done")
    assert again.bar.n == pytest.approx(1.0)
    again.close()


@pytest.mark.slow
def test_ray_backend_same_report_layout(run_cli, local_run):
    pytest.importorskip("ray", reason="the ray extra is not installed (pip install '.[ray]')")
    local, code, stdout, err = local_run
    expected = check_first_call(local, code, stdout)
    out = local.parent / "ray"
    corrupt_checkpoint(out)
    code, stdout, err = tiny_compare(
        run_cli, out, "--steps", "60", "--jobs", "2", "--backend", "ray"
    )
    data = check_first_call(out, code, stdout)
    assert layout(out) == layout(local)
    # Same seeds, one thread each: the same numbers (error texts name their folder).
    for row in data["table"] + expected["table"]:
        row["failed_runs"] = [f["run"] for f in row["failed_runs"]]
    assert data["table"] == expected["table"]
    assert data["curves"] == expected["curves"]


def test_tabular_compare_reuses_the_tabular_runs(run_cli, tmp_path):
    out = tmp_path / "tab"
    argv = ["compare", "--tabular", "--env", "cliff", "--methods", "mc", "lvs", "--seeds", "2"]
    argv += ["--episodes", "60", "--gammas", "0.9", "1", "--out", str(out), "--jobs", "1"]
    code, stdout, err = run_cli([*argv, "--quiet", "--set", "tabular.eval_every=20"])
    assert code == 0, err
    assert "| cliff | tabular mc | 1 | 2/2 |" in stdout
    data = json.loads((out / "report.json").read_text())
    cfg = resolve_config("cliff", [], ["tabular.eval_every=20", "tabular.episodes=60"])
    for row in data["table"]:
        seeds = [tabular.run_seed(cfg, row["method"], row["gamma"], s) for s in (0, 1)]
        expected = tabular.aggregate("cliff", seeds)
        assert row["final_mean"] == pytest.approx(expected["final_mean"])
        assert row["final_std"] == pytest.approx(expected["final_std"])
        assert row["family"] == "tabular"
    assert {s["method"] for s in data["gamma_sweep"]} == {"mc", "lvs"}
    assert (out / "gamma.png").is_file()
    assert (out / "cliff/tabular-lvs/gamma0.9/seed1/policies").is_dir()


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "argv, message",
    [
        (["compare", "--methods", "dreamer,nope"], "unknown method 'nope'"),
        (["compare", "--env", "nowhere"], "nowhere"),
        (["compare", "--seeds", "0"], "positive"),
        (["compare", "--seeds", "abc"], "positive"),
        (["compare", "--seeds", "-1"], "positive"),
        (["compare", "--gammas", "1.5"], "gamma"),
        (["compare", "--tabular", "--methods", "dreamer"], "unknown tabular method"),
        (["compare", "--tabular", "--steps", "10"], "--tabular"),
        (["compare", "--episodes", "10"], "--tabular"),
        (["compare", "--set", "seed=3"], "--seeds"),
        (["compare", "--set", "model.nope=1"], "model.nope"),
        (["compare", "--size", "huge"], "unknown size"),
        (["compare", "--address", "auto"], "--backend ray"),
        (["compare", "--backend", "spark"], "spark"),
        (["report", "missing-dir"], "not a folder"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(run_cli, tmp_path, argv, message):
    code, out, err = run_cli([*argv, *(["--out", str(tmp_path / "o")] * (argv[0] == "compare"))])
    assert_usage_error(code, out, err)
    assert message in err
    assert not (tmp_path / "o").exists()  # nothing written before the input is checked


def test_report_of_a_folder_without_runs(run_cli, tmp_path):
    assert_usage_error(*run_cli(["report", str(tmp_path)]))


def test_ray_backend_without_ray(run_cli, tmp_path, monkeypatch):
    monkeypatch.setattr(compare, "ray_available", lambda: False)
    code, out, err = run_cli(["compare", "--backend", "ray", "--out", str(tmp_path / "o")])
    assert_usage_error(code, out, err)
    assert "dreamer-lvs[ray]" in err


def test_oversubscription_warning():
    assert compare.oversubscription(runs=5, jobs=2, threads=1, cores=2) is None
    assert compare.oversubscription(runs=1, jobs=8, threads=2, cores=2) is None
    assert compare.oversubscription(runs=0, jobs=8, threads=1, cores=2) is None
    warning = compare.oversubscription(runs=5, jobs=5, threads=1, cores=2)
    assert warning is not None and warning.startswith("5 runs at a time x 1 threads on 2 cores")
    assert compare.oversubscription(runs=3, jobs=2, threads=2, cores=2) is not None


def test_a_stopped_comparison_starts_no_queued_job(tmp_path, monkeypatch):
    # Jobs already on the pool's call queue when Ctrl-C stops the comparison return None
    # without touching their folder (the pool's shutdown would otherwise run them all).
    import threading

    plan = compare.Plan(envs=["cliff"], methods=["lvs"], seeds=1, size="tiny", steps=200)
    (job,) = compare.build_jobs(plan, tmp_path)
    stop = threading.Event()
    monkeypatch.setattr(compare, "_STOP", stop)
    stop.set()
    assert compare._run_unless_stopped(job) is None
    assert not job.run_dir.exists()
    stop.clear()
    monkeypatch.setattr(compare, "run_job", lambda job: {"name": job.name, "state": "interrupted"})
    assert compare._run_unless_stopped(job)["state"] == "interrupted"
    assert stop.is_set()  # set in the worker, before it takes the next job


def test_pool_records_the_runs_that_end_after_ctrl_c(tmp_path):
    """Ctrl-C in the parent: the runs already running end and are reported as their
    run.json says (that queued ones then start not at all is the test above)."""
    plan = compare.Plan(
        envs=["cliff"],
        methods=["mc"],
        seeds=3,
        tabular=True,
        overrides=["tabular.episodes=60", "tabular.eval_every=20"],
    )
    jobs = compare.build_jobs(plan, tmp_path)
    for job in jobs:
        job.run_dir.mkdir(parents=True)
    ended = []

    def poll(pending):
        if any(compare.read_status(job.run_dir).get("state") == "running" for job in jobs):
            raise KeyboardInterrupt  # as Ctrl-C reaches the parent

    def on_done(job, outcome, error):
        ended.append((job.name, outcome["state"] if outcome else None, error))

    with pytest.raises(KeyboardInterrupt):
        compare._run_pool(jobs, 2, on_done, poll, interval=0.05)
    states = {job.name: compare.read_status(job.run_dir).get("state") for job in jobs}
    assert ended, states
    assert sorted(ended) == sorted((n, "done", None) for n, s in states.items() if s == "done")


def test_lvs_off_is_lvs_with_revisit_off_beside_lvs(tmp_path):
    plan = compare.Plan(envs=["cliff"], seeds=1, size="tiny", obs="vector", steps=100)
    jobs = {job.method: job for job in compare.build_jobs(plan, tmp_path)}
    assert list(jobs) == ["dreamer", "ta", "lvs", "lvs-off"]  # the control by default
    off, lvs = jobs["lvs-off"], jobs["lvs"]
    assert off.cfg.train.method == "lvs" and off.cfg.lvs.revisit == "off"
    assert lvs.cfg.lvs.revisit == "code"
    assert dataclasses.replace(off.cfg, lvs=lvs.cfg.lvs) == lvs.cfg  # otherwise identical
    assert off.run_dir.parent.parent.name == "lvs-off"
    # the arm's override wins over a --set for every run
    plan = dataclasses.replace(plan, methods=["lvs-off"], overrides=["lvs.revisit=code"])
    (job,) = compare.build_jobs(plan, tmp_path)
    assert job.cfg.lvs.revisit == "off"
