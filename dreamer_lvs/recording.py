"""Rerun recordings of greedy evaluations (``dreamer-lvs replay`` opens them: ``viewer.py``).

A run's recordings are ``RUN_DIR/recordings/eval-{tag}.rrd``, one file per recorded
evaluation, each written to a temporary file and renamed. Every file of a run carries the
run folder's name as its recording id, so the viewer merges a run's files into one
recording that can be scrubbed through training; several runs open as separate
recordings of the one application ``dreamer-lvs``.

Entity paths (``{tag}`` is the evaluation's env step, ``%08d``, with ``-eval`` appended for
``dreamer-lvs eval --record``; ``{k}`` the episode):

- ``world/map/...`` (static): the top-down map drawn from the world's geometry: grid cells,
  cliff, slip and dead areas, items, start and goal; room walls and floor cells; maze
  rooms, dead zone, guards and target; table, wall, straight line and cube.
- ``eval/{tag}/ep{k}/...`` on the timeline ``step`` (the step within the episode):
  ``obs`` (the observation frame, JPEG or PNG; a bar chart for vector observations),
  ``imagined/obs`` (the decoded frame of an open-loop imagined rollout from the same start
  state under the same actions), ``imagined/reward``, ``imagined/cont``, ``reward``,
  ``action``, ``values/v`` or ``values/q_rv`` and ``values/q_lv`` (one series per action),
  ``map/trajectory``, ``map/agent``, ``map/revisits`` (steps whose state was visited before
  in the episode), ``map/cycle`` (the closed cycle the episode ended in), ``map/traps`` (cells
  of transient traps of the exact analysis, grid worlds), ``log`` (a text line per step).
- ``training/...`` on the timeline ``train_step`` (environment steps of training):
  ``policy`` (the greedy action of every grid cell as an arrow; orange inside a trap),
  ``traps`` (transient-trap cells, like the paper's Fig. 9(a)), ``trajectory`` and
  ``revisits`` (greedy episode 0), ``curves/*`` (the evaluation figures),
  ``episodes/return`` (training episodes) and ``loss/*``.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch

import worlds
from worlds.maps import WorldMap, raster

APP_ID = "dreamer-lvs"
FOLDER = "recordings"
RRD_MAGIC = b"RRF"  # rerun's .rrd files start with "RRF2" (the version digit may change)
EPISODE_TIMELINE, TRAIN_TIMELINE = "step", "train_step"
CURVE_KEYS = (
    "mean_return",
    "success_rate",
    "trap_states",
    "trap_states_held",
    "cycle_rate",
    "start_v",
    "start_q_max",
    "revisit_precision",
    "revisit_recall",
)
LOSS_KEYS = ("loss/model", "loss/actor", "loss/critic", "loss/image", "loss/vector")
TRAP_COLOR = (255, 140, 0)
PATH_COLOR = (30, 80, 220)
REVISIT_COLOR = (230, 0, 200)


# ------------------------------------------------------------------------ world maps


def world_map(env) -> WorldMap:
    """The map of ``env``'s world, in raster pixels, as the world supplies it."""
    return worlds.top_down_map(env)


def log_world_map(rec, wmap: WorldMap) -> None:
    """The static map under ``world/map``: ``image`` (the filled regions), ``regions``
    (their outlines and names) and ``markers``."""
    import rerun as rr

    if wmap.regions:
        rec.log("world/map/image", _encode(raster(wmap), 0, draw_order=-10.0), static=True)
        lo = np.array([r[1:3] for r in wmap.regions], np.float32)
        hi = np.array([r[3:5] for r in wmap.regions], np.float32)
        rec.log(
            "world/map/regions",
            rr.Boxes2D(
                mins=lo,
                sizes=hi - lo,
                colors=(90, 90, 90, 90),
                labels=[r[0] for r in wmap.regions],
                show_labels=False,
                radii=0.5,
                draw_order=0.0,
            ),
            static=True,
        )
    if wmap.markers:
        rec.log(
            "world/map/markers",
            rr.Points2D(
                [m[1:3] for m in wmap.markers],
                colors=[m[3] for m in wmap.markers],
                labels=[m[0] for m in wmap.markers],
                radii=_scale(wmap) * 0.25,
                draw_order=1.0,
            ),
            static=True,
        )


def _scale(wmap: WorldMap) -> float:
    """A length about one grid cell of the map (for radii and line widths)."""
    return float(wmap.unit if wmap.unit is not None else 1.0)


# ------------------------------------------------------------------- tracing episodes


@dataclass
class Trace:
    """One greedy episode, step by step (``T`` steps; states ``s_0 .. s_T``)."""

    frames: list[np.ndarray] = field(default_factory=list)  # T+1 observation frames
    vectors: list[np.ndarray] = field(default_factory=list)  # T+1 vector observations
    infos: list[dict] = field(default_factory=list)  # T+1 ``{"position": ...}`` of each state
    keys: list[Any] = field(default_factory=list)  # T+1 revisit keys
    actions: list[Any] = field(default_factory=list)  # T env actions
    model_actions: list[torch.Tensor] = field(default_factory=list)  # T (A,)
    rewards: list[float] = field(default_factory=list)  # T
    values: list[dict[str, np.ndarray]] = field(default_factory=list)  # T
    start: dict[str, torch.Tensor] | None = None  # posterior state at s_0
    terminated: bool = False
    truncated: bool = False


def _frame(obs: dict[str, np.ndarray]) -> np.ndarray | None:
    for v in obs.values():
        if v.ndim == 3:
            return np.ascontiguousarray(v[..., :3])
    return None


def _vector(obs: dict[str, np.ndarray]) -> np.ndarray | None:
    parts = [np.asarray(v, np.float32).ravel() for v in obs.values() if v.ndim == 1]
    return np.concatenate(parts) if parts else None


@torch.no_grad()
def trace_episode(agent, env, seed: int) -> Trace:
    """A greedy episode as :func:`dreamer_lvs.evaluation.run_episodes` plays it (same seed,
    same actions), keeping what a recording shows."""
    from dreamer_lvs.world_model import ObsSpec

    spec = ObsSpec.from_space(env.observation_space)
    trace = Trace()
    obs, info = env.reset(seed=seed)
    carry, first = agent.initial_carry(), True
    while True:
        parts = spec.split(obs)
        trace.frames.append(_frame(parts))
        trace.vectors.append(_vector(parts))
        trace.infos.append({"position": info.get("position")})
        trace.keys.append(info.get("revisit_key"))
        action, model_action, carry = agent.act(parts, first, carry, greedy=True)
        if first:
            trace.start = {k: v.clone() for k, v in carry[0].items()}
        values = agent.behavior.values(agent.wm.rssm.feature(carry[0]))
        trace.values.append({k: v[0].float().cpu().numpy() for k, v in values.items()})
        trace.actions.append(action)
        trace.model_actions.append(model_action[0].float())
        obs, reward, terminated, truncated, info = env.step(action)
        trace.rewards.append(float(reward))
        first = False
        if terminated or truncated:
            break
    parts = spec.split(obs)
    trace.frames.append(_frame(parts))
    trace.vectors.append(_vector(parts))
    trace.infos.append({"position": info.get("position")})
    trace.keys.append(info.get("revisit_key"))
    trace.terminated, trace.truncated = bool(terminated), bool(truncated and not terminated)
    return trace


@torch.no_grad()
def imagine_open_loop(agent, start: dict[str, torch.Tensor], actions: Sequence[torch.Tensor]):
    """The prior rolled from ``start`` under the episode's own actions (no observations),
    decoded: ``(frames (T+1, H, W, 3) uint8 | None, vectors (T+1, d) | None, reward (T,),
    cont (T,))``; index 0 decodes the start state itself."""
    from dreamer_lvs.networks import symexp

    wm = agent.wm
    state, feats = start, [wm.rssm.feature(start)]
    for action in actions:
        state = wm.rssm.img_step(state, action[None].to(agent.device), greedy=True)
        feats.append(wm.rssm.feature(state))
    feat = torch.cat(feats, 0).float()  # (T+1, F)
    with agent.autocast():
        frames = vectors = None
        if hasattr(wm, "image_decoder"):
            img = wm.image_decoder(feat).float()[:, :3]  # (T+1, 3, H, W) in [-0.5, 0.5]
            img = ((img + 0.5).clamp(0, 1) * 255).round().to(torch.uint8)
            frames = img.permute(0, 2, 3, 1).cpu().numpy()
        if hasattr(wm, "vector_decoder"):
            vectors = symexp(wm.vector_decoder(feat).float()).cpu().numpy()
        reward = wm.reward(feat[1:]).float().cpu().numpy()
        cont = wm.cont(feat[1:]).float().cpu().numpy()
    return frames, vectors, reward, cont


def revisit_steps(keys: Sequence[Any]) -> list[int]:
    """Indices ``t`` whose key occurred at an earlier index (None keys never match)."""
    seen, out = set(), []
    for t, key in enumerate(keys):
        if key is None:
            continue
        if key in seen:
            out.append(t)
        seen.add(key)
    return out


# ---------------------------------------------------------------------- the recording


def _encode(frame: np.ndarray, jpeg_quality: int, draw_order: float | None = None):
    import rerun as rr

    bgr = cv2.cvtColor(frame, cv2.COLOR_RGB2BGR)
    if jpeg_quality > 0:
        ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
        media = "image/jpeg"
    else:
        ok, buf = cv2.imencode(".png", bgr, [cv2.IMWRITE_PNG_COMPRESSION, 9])
        media = "image/png"
    assert ok, "image encoding failed"
    return rr.EncodedImage(contents=buf.tobytes(), media_type=media, draw_order=draw_order)


def _pos_array(positions) -> np.ndarray:
    pts = [p for p in positions if p is not None]
    return np.array(pts, np.float32).reshape(-1, 2)


def _log_series_names(rec, prefix: str, trace: Trace, names: list[str]) -> None:
    import rerun as rr

    for key in ("q_rv", "q_lv"):
        if key in trace.values[0]:
            series = rr.SeriesLines(names=[f"{key} {a}" for a in names])
            rec.log(f"{prefix}/values/{key}", series, static=True)
    if "v" in trace.values[0]:
        rec.log(f"{prefix}/values/v", rr.SeriesLines(names=["v"]), static=True)
    rec.log(f"{prefix}/action", rr.SeriesPoints(names=["action"], marker_sizes=[3.0]), static=True)
    for key, name in (("reward", "reward"), ("imagined/reward", "imagined reward")):
        rec.log(f"{prefix}/{key}", rr.SeriesLines(names=[name]), static=True)
    rec.log(f"{prefix}/imagined/cont", rr.SeriesLines(names=["imagined continue"]), static=True)
    legend = " ".join(f"{i}={a}" for i, a in enumerate(names))
    rec.log(f"{prefix}/action_names", rr.TextDocument(legend), static=True)


def _log_frames(rec, prefix: str, t: int, trace: Trace, imagined, quality: int) -> None:
    """The real observation of step ``t`` and the imagined one beside it."""
    import rerun as rr

    frames, vectors = imagined
    if trace.frames[t] is not None:
        rec.log(f"{prefix}/obs", _encode(trace.frames[t], quality))
    elif trace.vectors[t] is not None:
        rec.log(f"{prefix}/obs", rr.BarChart(trace.vectors[t]))
    if frames is not None:
        rec.log(f"{prefix}/imagined/obs", _encode(frames[t], quality))
    elif vectors is not None:
        rec.log(f"{prefix}/imagined/obs", rr.BarChart(vectors[t]))


def _log_map_step(rec, prefix: str, t: int, positions, revisits, scale: float) -> None:
    """Trajectory so far, the agent, and the revisited steps so far."""
    import rerun as rr

    path = _pos_array(positions[: t + 1])
    if len(path):
        strip = rr.LineStrips2D([path], colors=PATH_COLOR, radii=0.05 * scale, draw_order=3.0)
        rec.log(f"{prefix}/map/trajectory", strip)
        agent = rr.Points2D(path[-1:], colors=PATH_COLOR, radii=0.3 * scale, draw_order=5.0)
        rec.log(f"{prefix}/map/agent", agent)
    seen = _pos_array([positions[i] for i in sorted(revisits) if i <= t])
    points = rr.Points2D(seen, colors=REVISIT_COLOR, radii=0.12 * scale, draw_order=4.0)
    rec.log(f"{prefix}/map/revisits", points)


def _log_step_scalars(rec, prefix: str, t: int, trace: Trace, img_reward, img_cont) -> int | float:
    """Values, action, reward and imagined reward / continue of step ``t``; the action."""
    import rerun as rr

    for key, v in trace.values[t].items():
        rec.log(f"{prefix}/values/{key}", rr.Scalars(np.atleast_1d(v).astype(float)))
    action = trace.actions[t]
    index = int(action) if np.ndim(action) == 0 else float(np.asarray(action).ravel()[0])
    rec.log(f"{prefix}/action", rr.Scalars([index]))
    rec.log(f"{prefix}/reward", rr.Scalars([trace.rewards[t]]))
    rec.log(f"{prefix}/imagined/reward", rr.Scalars([float(img_reward[t])]))
    rec.log(f"{prefix}/imagined/cont", rr.Scalars([float(img_cont[t])]))
    return index


def log_episode(rec, prefix: str, trace: Trace, agent, env, wmap: WorldMap, cfg, traps) -> None:
    """Log one traced episode under ``prefix`` on the ``step`` timeline.

    Args:
        traps: map positions ``(N, 2)`` of transient-trap cells (grid worlds), or None.
    """
    import rerun as rr

    from dreamer_lvs.traps import detect_cycle

    names = worlds.action_names(env)
    frames, vectors, img_reward, img_cont = imagine_open_loop(
        agent, trace.start, trace.model_actions
    )
    positions = [wmap.to_map(info) for info in trace.infos]
    revisits = set(revisit_steps(trace.keys))
    cycle = detect_cycle(trace.keys, trace.rewards, trace.truncated)
    T, scale = len(trace.rewards), _scale(wmap)
    rec.reset_time()
    _log_series_names(rec, prefix, trace, names)
    for t in range(T + 1):
        rec.set_time(EPISODE_TIMELINE, sequence=t)
        _log_frames(rec, prefix, t, trace, (frames, vectors), cfg.record.jpeg_quality)
        if t == 0 and traps is not None:
            boxes = rr.Boxes2D(
                centers=traps,
                sizes=np.full_like(traps, 0.9 * scale),
                colors=TRAP_COLOR,
                radii=0.08 * scale,
                draw_order=2.0,
            )
            rec.log(f"{prefix}/map/traps", boxes)
        _log_map_step(rec, prefix, t, positions, revisits, scale)
        text, level = f"t={t}", "INFO"
        if t < T:
            index = _log_step_scalars(rec, prefix, t, trace, img_reward, img_cont)
            name = names[index] if isinstance(index, int) and index < len(names) else index
            text += f" action={name} reward={trace.rewards[t]:g}"
        if t in revisits:
            text += " revisit"
        if t == T:
            end = "terminated" if trace.terminated else "time limit"
            text += f" end ({end}), return {sum(trace.rewards):g}"
        if t == T and cycle is not None:
            text, level = text + f", closed cycle of {len(cycle) - 1} steps", "WARN"
            cyc = _pos_array(positions[T + 1 - len(cycle) :])
            strip = rr.LineStrips2D([cyc], colors=TRAP_COLOR, radii=0.12 * scale, draw_order=4.5)
            rec.log(f"{prefix}/map/cycle", strip)
        rec.log(f"{prefix}/log", rr.TextLog(text, level=level))


def trap_cells(env, policy: np.ndarray | None) -> tuple[np.ndarray | None, Any]:
    """``(map positions (N, 2) of transient-trap cells, TrapReport)`` of a grid policy."""
    from dreamer_lvs.traps import find_traps

    if policy is None:
        return None, None
    model = env.unwrapped.model()
    report = find_traps(model.P, policy, model.terminal, model.start)
    cells = sorted({model.states[i][:2] for i in report.transient_states})
    wmap = world_map(env)
    pts = [wmap.cells((x, y)) for x, y in cells]
    return np.array(pts, np.float32).reshape(-1, 2), report


def log_training(
    rec, env, wmap: WorldMap, step: int, policy, traps, trace: Trace | None, curves: dict
) -> None:
    """The training-level entities at ``train_step = step``."""
    import rerun as rr

    rec.reset_time()
    rec.set_time(TRAIN_TIMELINE, sequence=step)
    scale = _scale(wmap)
    if policy is not None and wmap.cells is not None:
        model = env.unwrapped.model()
        base = env.unwrapped
        flags0 = (0,) * len(getattr(base, "items", ()))
        _, report = trap_cells(env, policy)
        inside = report.transient_states if report is not None else frozenset()
        idx = [
            i
            for i, s in enumerate(model.states)
            if tuple(s[2:]) == flags0 and not model.terminal[i]
        ]
        origins = np.array([wmap.cells(model.states[i]) for i in idx], np.float32).reshape(-1, 2)
        vectors = wmap.moves[policy[idx]] * 0.7 if idx else np.zeros((0, 2))
        rec.log(
            "training/policy",
            rr.Arrows2D(
                origins=origins - vectors / 2,
                vectors=vectors,
                colors=[TRAP_COLOR if i in inside else (20, 20, 20) for i in idx],
                radii=0.04 * scale,
                draw_order=3.0,
            ),
        )
        rec.log(
            "training/traps",
            rr.Boxes2D(
                centers=traps,
                sizes=np.full_like(traps, 0.9 * scale),
                colors=TRAP_COLOR,
                radii=0.08 * scale,
                draw_order=2.0,
            ),
        )
    if trace is not None:
        path = _pos_array([wmap.to_map(i) for i in trace.infos])
        rec.log(
            "training/trajectory",
            rr.LineStrips2D([path], colors=PATH_COLOR, radii=0.05 * scale, draw_order=4.0),
        )
        rv = revisit_steps(trace.keys)
        pts = _pos_array([wmap.to_map(trace.infos[i]) for i in rv])
        rec.log(
            "training/revisits",
            rr.Points2D(pts, colors=REVISIT_COLOR, radii=0.12 * scale, draw_order=4.5),
        )
    for env_step, figures in curves.get("evals", []):
        rec.set_time(TRAIN_TIMELINE, sequence=int(env_step))
        for key, value in figures.items():
            if not isinstance(value, bool) and math.isfinite(value):
                rec.log(f"training/curves/{key}", rr.Scalars([float(value)]))
    for env_step, ret in curves.get("episodes", []):
        rec.set_time(TRAIN_TIMELINE, sequence=int(env_step))
        rec.log("training/episodes/return", rr.Scalars([float(ret)]))
    for env_step, losses in curves.get("losses", []):
        rec.set_time(TRAIN_TIMELINE, sequence=int(env_step))
        for key, value in losses.items():
            rec.log(f"training/{key}", rr.Scalars([float(value)]))


def training_curves(run_dir: Path, record: dict | None, since: int, until: int) -> dict:
    """The curves of ``(since, until]`` from the run folder's logs: evaluation figures
    (``evals.jsonl``, then ``record``, the evaluation being recorded, at ``until``),
    training-episode returns and losses. The trainer writes the metrics row of a step
    after that step's evaluation, so losses are taken from ``[since, until]``."""
    from dreamer_lvs.logger import read_jsonl

    def rows(name, first=since + 1):
        path = run_dir / f"{name}.jsonl"
        if not path.exists():
            return []
        return [r for r in read_jsonl(path) if first <= r.get("env_step", -1) <= until]

    def figures(r):
        return {k: r[k] for k in CURVE_KEYS if isinstance(r.get(k), (int, float))}

    evals = {r["env_step"]: figures(r) for r in rows("evals")}
    if record is not None:
        evals[until] = figures(record)
    episodes = [(r["env_step"], r["return"]) for r in rows("episodes")]
    losses = [
        (r["env_step"], {k: r[k] for k in LOSS_KEYS if isinstance(r.get(k), (int, float))})
        for r in rows("metrics", first=since)  # the row at ``since`` follows its evaluation
    ]
    return {"evals": sorted(evals.items()), "episodes": episodes, "losses": losses}


def blueprint(tag: str, episode: int = 0, training: bool = False):
    """The layout: an episode tab (timeline ``step``) and a training tab (``train_step``);
    ``training`` opens on the training tab."""
    import rerun.blueprint as rrb

    ep = f"/eval/{tag}/ep{episode}"
    episode_tab = rrb.Horizontal(
        rrb.Vertical(
            rrb.Horizontal(
                rrb.Spatial2DView(origin=f"{ep}/obs", name="observation"),
                rrb.Spatial2DView(origin=f"{ep}/imagined/obs", name="imagined (open loop)"),
            ),
            rrb.Spatial2DView(
                origin="/",
                contents=["+ /world/map/**", f"+ {ep}/map/**"],
                name="map: trajectory, revisits, cycle, traps",
            ),
            row_shares=[1, 1],
        ),
        rrb.Vertical(
            rrb.TimeSeriesView(origin=f"{ep}/values", name="critic values"),
            rrb.TimeSeriesView(
                origin=ep,
                contents=[f"+ {ep}/reward", f"+ {ep}/action", f"+ {ep}/imagined/**"],
                name="reward, action, imagined reward and continue",
            ),
            rrb.TextLogView(origin=f"{ep}/log", name="steps"),
        ),
        column_shares=[3, 2],
        name=f"episode {episode} at {tag} (timeline step)",
    )
    training_tab = rrb.Horizontal(
        rrb.Spatial2DView(
            origin="/",
            contents=[
                "+ /world/map/**",
                "+ /training/policy",
                "+ /training/traps",
                "+ /training/trajectory",
                "+ /training/revisits",
            ],
            name="greedy policy and traps over training",
        ),
        rrb.Vertical(
            rrb.TimeSeriesView(origin="/training/curves", name="evaluations"),
            rrb.TimeSeriesView(
                origin="/training",
                contents=["+ /training/episodes/**", "+ /training/loss/**"],
                name="training episodes and losses",
            ),
        ),
        name="training (timeline train_step)",
    )
    return rrb.Blueprint(
        rrb.Tabs(episode_tab, training_tab, active_tab=1 if training else 0),
        rrb.TimePanel(timeline=TRAIN_TIMELINE if training else EPISODE_TIMELINE),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
    )


def due(record_cfg, evals_done: int) -> bool:
    """Whether the evaluation numbered ``evals_done`` (1 = the first) is recorded."""
    return record_cfg.every > 0 and (evals_done - 1) % record_cfg.every == 0


def record_evaluation(
    run_dir: str | Path,
    agent,
    env,
    cfg,
    seed: int,
    step: int,
    record: dict | None = None,
    since: int = -1,
    tag: str | None = None,
) -> Path:
    """Trace ``cfg.record.episodes`` greedy episodes (seeds ``seed, seed + 1, ...``, the
    first episodes of the evaluation with that seed) and write their recording.

    Args:
        run_dir: the run folder; the file goes to ``run_dir/recordings/eval-{tag}.rrd``.
        step: the training env step of the evaluation (the ``train_step`` time).
        record: the evaluation record (curves); None: no evaluation curves.
        since: training curves are taken from ``(since, step]`` of the run's logs.
        tag: the evaluation's name in entity paths (default ``%08d`` of ``step``).

    Returns:
        The path of the written ``.rrd`` file.
    """
    import rerun as rr

    from dreamer_lvs.evaluation import greedy_grid_policy

    run_dir = Path(run_dir)
    tag = tag or f"{step:08d}"
    out = run_dir / FOLDER / f"eval-{tag}.rrd"
    out.parent.mkdir(parents=True, exist_ok=True)
    was_training = agent.training
    agent.eval()
    wmap = world_map(env)
    policy = None
    if cfg.train.method != "ta":  # ta's greedy policy depends on the time (no policy graph)
        policy = greedy_grid_policy(agent, env)
    traps, _ = trap_cells(env, policy)
    traces = [trace_episode(agent, env, seed + k) for k in range(cfg.record.episodes)]
    fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=f".{out.name}.", suffix=".tmp")
    os.close(fd)
    try:
        rec = rr.RecordingStream(APP_ID, recording_id=run_dir.resolve().name, send_properties=False)
        rec.save(tmp)
        rec.send_blueprint(blueprint(tag), make_active=True)
        log_world_map(rec, wmap)
        curves = training_curves(run_dir, record, since, step)
        log_training(rec, env, wmap, step, policy, traps, traces[0] if traces else None, curves)
        for k, trace in enumerate(traces):
            log_episode(rec, f"eval/{tag}/ep{k}", trace, agent, env, wmap, cfg, traps)
        rec.flush()
        rec.disconnect()
        del rec
        os.replace(tmp, out)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    finally:
        agent.train(was_training)
    return out


# ------------------------------------------------------------------------------ replay
