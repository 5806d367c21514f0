"""Rerun recordings: every entity of a recording read back with rerun's chunk reader
(paths, timelines, row counts), trap highlighting with a planted trap, ``replay`` errors,
the web viewer on 127.0.0.1, and a headless-Chromium screenshot of a recording."""

from __future__ import annotations

import contextlib
import io
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from collections import defaultdict
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from helpers import TINY as BASE
from helpers import load_script

import worlds
from dreamer_lvs import cli, recording, viewer
from dreamer_lvs.config import load_config
from dreamer_lvs.logger import read_jsonl
from dreamer_lvs.trainer import build_agent
from worlds import maps

rr = pytest.importorskip("rerun")
web_screenshot = load_script("web_screenshot")

TINY = [*BASE, "--set", "train.threads=1", "--set", "record.episodes=2"]
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def _home(tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.setenv("RERUN_ANALYTICS", "off")


@pytest.fixture(scope="module")
def lvs_run(tmp_path_factory):
    """A tiny lvs run on Cliff-Walking from pixels: 120 steps, evaluations at 60 and 120,
    each recorded with 2 episodes."""
    tmp = tmp_path_factory.mktemp("rec")
    os.environ.setdefault("RERUN_ANALYTICS", "off")
    argv = ["train", "--env", "cliff", "--method", "lvs", "--obs", "pixels", "--steps", "120"]
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        code = cli.main([*argv, "--logdir", str(tmp / "logs"), *TINY])
    assert code == 0
    return Path(out.getvalue().strip().splitlines()[-1])


def read(path: Path):
    """``(rows, timelines, chunks, stores)`` of a recording: rows and timeline names per
    ``(entity, static)``, the chunks per entity, and the reader's store entries."""
    reader = rr.chunk.RrdReader(path)
    rows, timelines, chunks = defaultdict(int), defaultdict(set), defaultdict(list)
    for chunk in reader.store().stream():
        key = (chunk.entity_path, chunk.is_static)
        rows[key] += chunk.num_rows
        timelines[key] |= set(chunk.timeline_names)
        chunks[chunk.entity_path].append(chunk)
    return rows, timelines, chunks, reader


def column(chunks, name: str) -> list:
    """Every row's value of one component column (e.g. ``Arrows2D:vectors``)."""
    out = []
    for chunk in chunks:
        batch = chunk.to_record_batch()
        if name in batch.schema.names:
            out += batch.column(name).to_pylist()
    return out


def test_training_writes_one_recording_per_evaluation(lvs_run):
    files = sorted((lvs_run / "recordings").glob("*.rrd"))
    assert [f.name for f in files] == ["eval-00000060.rrd", "eval-00000120.rrd"]
    evals = read_jsonl(lvs_run / "evals.jsonl")
    assert evals[-1]["final"] and "record_bytes" not in evals[-1]  # the final one: none
    for e, f in zip(evals[:-1], files, strict=True):
        assert e["record_bytes"] == f.stat().st_size and e["record_s"] > 0
    assert not list((lvs_run / "recordings").glob(".*tmp"))  # atomic: no temp files left


def test_recording_holds_every_entity_with_its_rows(lvs_run):
    evals = read_jsonl(lvs_run / "evals.jsonl")
    path = lvs_run / "recordings" / "eval-00000120.rrd"
    rows, timelines, chunks, reader = read(path)
    (store,) = reader.recordings()
    assert store.application_id == "dreamer-lvs" and store.recording_id == lvs_run.name
    assert reader.blueprints(), "a blueprint travels with the recording"
    for entity in ("image", "regions", "markers"):  # the map, from the world's geometry
        assert rows[(f"/world/map/{entity}", True)] == 1
    labels = set(column(chunks["/world/map/regions"], "Boxes2D:labels")[0])
    assert {"cliff/dead", "slip", "wall", "floor", "start", "goal"} <= labels
    for k in range(2):
        T = evals[-1]["lengths"][k]
        ep = f"/eval/00000120/ep{k}"
        per_state = ("obs", "imagined/obs", "map/trajectory", "map/agent", "map/revisits", "log")
        for name in per_state:
            assert rows[(f"{ep}/{name}", False)] == T + 1, name
            assert "step" in timelines[(f"{ep}/{name}", False)], name
        per_step = ("reward", "action", "imagined/reward", "imagined/cont")
        for name in (*per_step, "values/q_rv", "values/q_lv"):
            assert rows[(f"{ep}/{name}", False)] == T, name
        assert rows[(f"{ep}/map/traps", False)] == 1
        q = column(chunks[f"{ep}/values/q_rv"], "Scalars:scalars")
        assert all(len(v) == 4 for v in q)  # one series per action
        names = column(chunks[f"{ep}/values/q_lv"], "SeriesLines:names")[0]
        assert names == ["q_lv down", "q_lv up", "q_lv left", "q_lv right"]
        strips = column(chunks[f"{ep}/map/trajectory"], "LineStrips2D:strips")
        assert [len(s[0]) for s in strips] == list(range(1, T + 2))  # grows by one per step
        real = column(chunks[f"{ep}/obs"], "EncodedImage:blob")[0]
        imagined = column(chunks[f"{ep}/imagined/obs"], "EncodedImage:blob")[0]
        for blob in (real, imagined):
            img = cv2.imdecode(np.array(blob, np.uint8).ravel(), cv2.IMREAD_COLOR)
            assert img.shape == (16, 16, 3)
    for name in ("policy", "traps", "trajectory", "revisits"):
        key = (f"/training/{name}", False)
        assert rows[key] == 1 and "train_step" in timelines[key], name
    arrows = column(chunks["/training/policy"], "Arrows2D:vectors")[0]
    assert len(arrows) == 8 * 5 - 1  # every open cell of the 10 x 8 map but the goal
    for name in ("mean_return", "success_rate", "trap_states", "cycle_rate", "start_q_max"):
        assert rows[(f"/training/curves/{name}", False)] == 1, name
    episodes = [r for r in read_jsonl(lvs_run / "episodes.jsonl") if 60 < r["env_step"] <= 120]
    assert rows[("/training/episodes/return", False)] == len(episodes)
    metrics = read_jsonl(lvs_run / "metrics.jsonl")
    losses = [r for r in metrics if 60 <= r["env_step"] < 120]  # 120's row follows the eval
    assert rows[("/training/loss/model", False)] == len(losses) > 0


def test_eval_record_and_replay_errors(lvs_run, tmp_path, capsys):
    code = cli.main(["eval", str(lvs_run), "--episodes", "1", "--record", "--json"])
    out, err = capsys.readouterr()
    assert code == 0 and out.startswith("{")
    path = lvs_run / "recordings" / "eval-00000120-eval-s0.rrd"
    assert f"recording: {path}" in err
    rows, _, _, _ = read(path)
    assert rows[("/training/curves/mean_return", False)] == 2  # the run's two evaluations
    assert rows[("/eval/00000120-eval-s0/ep0/log", False)] >= 2
    empty = tmp_path / "empty"
    empty.mkdir()
    text = tmp_path / "notes.rrd"
    text.write_text("not a recording\n")
    for bad, words in (
        (tmp_path / "missing", "does not exist"),
        (empty, "holds no recordings"),
        (text, "is not a Rerun recording"),
    ):
        code = cli.main(["replay", str(lvs_run), str(bad)])
        out, err = capsys.readouterr()
        assert code == 2 and out == ""
        assert len(err.strip().splitlines()) == 1 and words in err, err


def tiny_agent(*overrides: str):
    presets = [ROOT / "configs/defaults.yaml", ROOT / "configs/size/tiny.yaml"]
    cfg = load_config(presets, ["train.threads=1", *overrides])
    from dreamer_lvs.envs import make_env

    env = make_env(cfg)
    torch.manual_seed(0)
    return cfg, env, build_agent(cfg, env, torch.device("cpu"))


def rgba(rgb) -> int:
    """A colour as rerun stores it (``0xRRGGBBAA``)."""
    return (rgb[0] << 24) | (rgb[1] << 16) | (rgb[2] << 8) | 255


def test_planted_trap_is_highlighted(tmp_path, monkeypatch):
    """Layout ``S.G/...`` (no slip): the start points down, the cell below points up, every
    other cell right: a two-state transient trap {(0, 0), (0, 1)}. The agent is made to
    follow that policy, so its greedy episode loops in the trap up to the time limit."""
    cfg, env, agent = tiny_agent("env.layout=S.G/...", "env.obs=vector", "train.method=dreamer")
    model = env.unwrapped.model()
    policy = np.full(model.num_states, 3)  # right
    policy[model.index[(0, 0)]] = 0  # down
    policy[model.index[(0, 1)]] = 1  # up
    cells, report = recording.trap_cells(env, policy)
    assert report.transient_states == {model.index[(0, 0)], model.index[(0, 1)]}
    assert cells.tolist() == [[8.0, 8.0], [8.0, 24.0]]  # map pixels, 16 per cell
    import dreamer_lvs.evaluation as evaluation

    monkeypatch.setattr(evaluation, "greedy_grid_policy", lambda agent, env: policy)
    real_act = agent.act

    def planted_act(obs, first, carry, greedy=False):
        _, _, (state, _) = real_act(obs, first, carry, greedy)
        a = int(policy[model.index[tuple(int(v) for v in obs["vector"])]])
        one_hot = torch.nn.functional.one_hot(torch.tensor([a]), 4).float()
        return a, one_hot, (state, one_hot)

    monkeypatch.setattr(agent, "act", planted_act)
    path = recording.record_evaluation(tmp_path, agent, env, cfg, 0, 500)
    assert path == tmp_path / "recordings" / "eval-00000500.rrd"
    rows, timelines, chunks, _ = read(path)
    boxes = column(chunks["/training/traps"], "Boxes2D:centers")[0]
    assert sorted(map(tuple, boxes)) == [(8.0, 8.0), (8.0, 24.0)]
    half = column(chunks["/training/traps"], "Boxes2D:half_sizes")[0]
    assert np.allclose(half, 0.45 * 16)  # a ring just inside each 16-pixel cell
    colors = column(chunks["/training/policy"], "Arrows2D:colors")[0]
    assert len(colors) == 5  # 6 cells; the goal is terminal
    assert sum(c == rgba(recording.TRAP_COLOR) for c in colors) == 2  # trap arrows in orange
    ep = "/eval/00000500/ep0"
    assert column(chunks[f"{ep}/map/traps"], "Boxes2D:centers")[0] == boxes
    T = env.spec.max_episode_steps  # the loop runs to the time limit
    assert rows[(f"{ep}/log", False)] == T + 1 and rows[(f"{ep}/values/v", False)] == T
    (cycle,) = column(chunks[f"{ep}/map/cycle"], "LineStrips2D:strips")
    assert sorted({tuple(p) for p in cycle[0]}) == [(8.0, 8.0), (8.0, 24.0)]
    logs = [text for (text,) in column(chunks[f"{ep}/log"], "TextLog:text")]
    assert "closed cycle of 2 steps" in logs[-1] and "revisit" in logs[2]
    revisits = column(chunks[f"{ep}/map/revisits"], "Points2D:positions")
    assert [len(r) for r in revisits[:4]] == [0, 0, 1, 2]  # s_2, s_3, ... revisit
    assert rows[(f"{ep}/obs", False)] == T + 1  # vector observations as bar charts
    assert column(chunks[f"{ep}/obs"], "BarChart:values")
    assert rows[(f"{ep}/imagined/obs", False)] == T + 1  # decoded vectors


def test_revisit_steps():
    assert recording.revisit_steps([(0,), (1,), (0,), None, (1,), None]) == [2, 4]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def web_viewer(run_dir: Path, tmp_path: Path):
    """``dreamer-lvs replay RUN --web`` in a subprocess; yields ``(url, web port)``."""
    port, grpc = _free_port(), _free_port()
    env = {**os.environ, "PYTHONPATH": str(ROOT), "DISPLAY": "", "WAYLAND_DISPLAY": ""}
    cmd = [sys.executable, "-m", "dreamer_lvs", "replay", str(run_dir), "--web"]
    cmd += ["--port", str(port), "--grpc-port", str(grpc), "--episode", "0"]
    log = open(tmp_path / "replay.log", "w+")  # noqa: SIM115
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env)
    try:
        deadline, status = time.monotonic() + 30, None
        while time.monotonic() < deadline and status is None:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=2) as r:
                    status = r.status
            except OSError:
                assert proc.poll() is None, (tmp_path / "replay.log").read_text()
                time.sleep(0.3)
        assert status == 200
        log.seek(0)
        lines = [line for line in log.read().splitlines() if line.startswith("web viewer:")]
        url = viewer.web_url(port, grpc)
        assert lines and url in lines[0]
        yield url, port
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=15)
        log.close()
    with pytest.raises(OSError):  # the viewer went down with replay
        urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=2)


def test_web_viewer_serves_on_localhost(lvs_run, tmp_path):
    with web_viewer(lvs_run, tmp_path) as (url, port):
        assert url.startswith(f"http://127.0.0.1:{port}/?url=rerun%2Bhttp://127.0.0.1:")


@pytest.mark.slow
def test_headless_chromium_renders_the_recording(lvs_run, tmp_path):
    """Serves a recording with ``replay --web`` and loads it in headless Chromium until the
    map is drawn. Skipped where Chromium is missing, except in CI (``CI`` set), where
    ``.ci/run`` installs it and a missing browser is a failure."""
    if web_screenshot.find_browser() is None:
        why = "no chromium + chromedriver (Debian packages chromium, chromium-driver)"
        if os.environ.get("CI"):
            pytest.fail(f"CI runs the browser test: {why}")
        pytest.skip(why)
    shot = tmp_path / "shot.png"

    def ready(rgb):  # the trajectory (vector primitives) is drawn in the map view
        return web_screenshot.colour_pixels(rgb, recording.PATH_COLOR) > 100

    with web_viewer(lvs_run, tmp_path) as (url, _):
        ok = web_screenshot.screenshot(url, shot, ready, wait=90, settle=0)
    img = cv2.imread(str(shot))
    assert img is not None and img.shape[1] == 1600
    assert ok, "the recording did not render in headless Chromium within 90 s"


@pytest.mark.parametrize(
    ("world", "labels"),
    [
        ("doom", {"dead zone", "target", "alcove", "west", "north", "east"}),
        ("jaco", {"table", "straight line", "wall", "start", "cube"}),
        ("youbot", {"wall", "cell 0", "cell 5"}),
    ],
)
def test_maps_of_the_simulated_worlds(world, labels):
    """Each world's map from its geometry, without starting its simulator; the start lies
    inside the map's raster."""
    import importlib

    wmap = getattr(maps, f"{world}_map")()
    assert labels <= {r[0] for r in wmap.regions} | {m[0] for m in wmap.markers}
    module = importlib.import_module(f"worlds.{world}")
    start = {"doom": lambda: module.START[:2], "jaco": lambda: module.cell_xy(3, 0)}
    start["youbot"] = lambda: module.START
    px = maps.to_pixels(wmap, 16.0)
    x, y = px.to_map({"position": start[world]()})
    h, w = maps.raster(px).shape[:2]
    assert 0 <= x < w and 0 <= y < h


def test_every_world_supplies_its_map_and_action_names():
    """The recorder draws every registered world through the world's own description."""
    for spec in worlds.WORLDS:
        assert spec.top_down_map is not None, spec.id
    env = worlds.make("gathering", obs="pixels")
    wmap = worlds.top_down_map(env)
    assert wmap.cells is not None and wmap.moves.shape == (4, 2) and wmap.unit == 16.0
    assert worlds.action_names(env) == ["down", "up", "left", "right"]
    env.close()
