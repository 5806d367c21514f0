"""The training loop: collect, replay, update, evaluate, checkpoint. One explicit loop.

Run folder layout (``logs/{world}__{method}__{seed}__{time}/``): ``config.yaml``,
``metrics.jsonl``, ``episodes.jsonl``, ``evals.jsonl``, ``results.json``,
``tensorboard/``, ``replay/chunk-*.npz``, ``checkpoint.pt``, ``recordings/eval-*.rrd``.
"""

from __future__ import annotations

import collections
import dataclasses
import json
import math
import signal
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

import worlds
from dreamer_lvs import recording
from dreamer_lvs.agent import Agent, bf16_warning, resolve_device
from dreamer_lvs.checkpoint import (
    FILENAME,
    CheckpointError,
    incompatibilities,
    load_checkpoint,
    save_checkpoint,
)
from dreamer_lvs.config import Config, config_to_dict
from dreamer_lvs.envs import make_env
from dreamer_lvs.evaluation import evaluate, run_episodes
from dreamer_lvs.io import atomic_write_json, atomic_write_text
from dreamer_lvs.logger import RunLogger, read_jsonl
from dreamer_lvs.prefill import HeldRandomActions
from dreamer_lvs.replay import Replay
from dreamer_lvs.revisit import LATENT_MODES, key_id
from dreamer_lvs.seeding import (
    CONFIRMATION,
    EVALUATION,
    FINAL_EVALUATION,
    PREFILL,
    REPLAY,
    TRAIN_EPISODE,
    stream_rng,
    stream_seed,
)
from dreamer_lvs.world_model import ObsSpec


@dataclasses.dataclass
class Counters:
    """Progress of a run; saved in checkpoints and restored on resume."""

    env_steps: int = 0
    episodes: int = 0
    updates: int = 0
    nonfinite: int = 0
    replay_steps: int = 0
    evals: int = 0
    update_credit: float = 0.0
    wall_s: float = 0.0
    confirmations: int = 0
    solved: bool = False
    cut: int = 0  # training episodes cut by a stop between episode ends (not resumed)
    episode_steps: int = 0  # steps of the episode in progress at the checkpoint
    final_step: int = 0  # env step of the last final evaluation logged (0 = none)


def seed_everything(seed: int) -> None:
    """Seed torch (CPU and CUDA); components get their own numpy generators."""
    torch.manual_seed(seed)


def setup_torch(cfg) -> torch.device:
    """Device and CPU thread settings."""
    device = resolve_device(cfg.train.device)
    if cfg.train.threads:
        torch.set_num_threads(cfg.train.threads)
    if device.type == "cuda":
        torch.backends.cuda.matmul.allow_tf32 = True
        torch.backends.cudnn.allow_tf32 = True
    return device


def world_max_return(name: str) -> float | None:
    try:
        return worlds.spec(name).max_return
    except ValueError:
        return None


LOGS = ("metrics", "episodes", "evals")
RECALL_WARNING = 0.5  # evaluations warn when the latent detector's recall falls below


def warn(message: str) -> None:
    """One warning line on stderr (above a progress bar, if one is shown)."""
    from tqdm import tqdm

    tqdm.write(f"dreamer-lvs: warning: {message}", file=sys.stderr)


def truncate_logs(run_dir: Path, env_steps: int) -> int:
    """Rewrite each JSON-lines log of ``run_dir`` (atomically) without the rows logged
    after env step ``env_steps`` and without a torn last line; returns the first
    TensorBoard step to purge, ``env_steps + 1``."""
    for name in LOGS:
        path = run_dir / f"{name}.jsonl"
        if path.is_file():
            kept = [r for r in read_jsonl(path) if r.get("env_step", 0) <= env_steps]
            atomic_write_text(path, "".join(json.dumps(r) + "\n" for r in kept))
    return env_steps + 1


def to_tensors(batch: dict[str, np.ndarray], device: torch.device) -> dict[str, torch.Tensor]:
    """Replay samples to device tensors (pinned on CUDA)."""
    out = {}
    for k, v in batch.items():
        t = torch.from_numpy(np.ascontiguousarray(v))
        if device.type == "cuda":
            t = t.pin_memory().to(device, non_blocking=True)
        out[k] = t
    return out


def build_agent(cfg, env, device: torch.device) -> Agent:
    """An agent for ``env``'s spaces."""
    spec = ObsSpec.from_space(env.observation_space)
    return Agent(spec, env.action_space, cfg, device)


class Trainer:
    """Owns the environment, agent, replay and logs of one run.

    Args:
        cfg: the resolved run config.
        run_dir: the run folder (created by the caller, holding ``config.yaml``).
        resume: continue from ``run_dir/checkpoint.pt`` and its replay.
        progress: show a progress bar on stderr.
        deadline: a ``time.perf_counter()`` reading (``CLOCK_MONOTONIC``, the same in every
            process) at which training stops.
    """

    def __init__(
        self,
        cfg,
        run_dir: str | Path,
        resume: bool = False,
        progress: bool = True,
        deadline: float | None = None,
    ):
        self.cfg, self.dir, self.progress = cfg, Path(run_dir), progress
        self.deadline = deadline
        seed_everything(cfg.seed)
        self.device = setup_torch(cfg)
        self.env = make_env(cfg)
        self.eval_env = make_env(cfg)
        self.spec = ObsSpec.from_space(self.env.observation_space)
        self.record_keys = cfg.train.method == "lvs" and cfg.lvs.revisit == "oracle"
        self.lvs_latent = cfg.train.method == "lvs" and cfg.lvs.revisit in LATENT_MODES
        self.agent = build_agent(cfg, self.env, self.device)
        if (warning := bf16_warning(self.agent)) is not None:
            print(f"dreamer-lvs: warning: {warning}", file=sys.stderr)
        t = cfg.train
        self.replay = Replay(
            t.capacity,
            t.length,
            stream_rng(cfg.seed, REPLAY),
            self.dir / "replay",
            t.chunk,
            recent=t.recent,
            recent_steps=t.recent_steps,
        )
        self.rng = stream_rng(cfg.seed, PREFILL)
        self.prefill_policy = HeldRandomActions(self.env.action_space, self.rng, t.prefill_hold)
        self.counters = Counters()
        self.max_return = world_max_return(cfg.env.name)
        self.last_return = math.nan
        self.loop_state: dict[str, Any] = {}
        if resume:
            self._restore()
        # Log rows written after the checkpoint (by a killed run) are dropped: the resumed
        # run writes them again, so the logs match an uninterrupted run's.
        purge = truncate_logs(self.dir, self.counters.env_steps) if resume else None
        self.logger = RunLogger(self.dir, purge_step=purge)
        if resume and (means := self.loop_state.get("metric_sums")) is not None:
            self.logger.sums.update(means["sums"])
            self.logger.counts.update(means["counts"])
        self.stop_requested = False
        self.checkpoint_due = False
        self.run_start: float | None = None
        self.zero_action = np.zeros(self.agent.actions, np.float32)
        self.last_greedy = math.nan
        self.updates_at_start = self.counters.updates

    # ----------------------------------------------------------- checkpoints

    def checkpoint(self) -> None:
        """Flush the replay's pending chunk, then write the checkpoint atomically.

        The loop checkpoints every ``train.checkpoint_every`` updates at the next episode
        end, so that a run killed later resumes exactly where an uninterrupted one would
        be; only the checkpoint at a stop may fall inside an episode."""
        self.replay.flush()
        self.counters.replay_steps = self.replay.steps
        self.counters.episode_steps = getattr(self, "episode_length", 0)
        counters = dataclasses.asdict(self.counters)
        if self.run_start is not None:  # mid-run: the wall so far
            counters["wall_s"] += time.perf_counter() - self.run_start
        rng = {
            "torch": torch.get_rng_state(),
            "numpy": self.rng.bit_generator.state,
            "replay": self.replay.rng.bit_generator.state,
        }
        if torch.cuda.is_available():
            rng["cuda"] = torch.cuda.get_rng_state_all()
        payload = {
            "agent": self.agent.state_dict(),
            "optimisers": {k: opt.state_dict() for k, opt in self.agent.opts.items()},
            "counters": counters,
            "rng": rng,
            "loop": {
                "last_return": self.last_return,
                "metric_sums": {"sums": dict(self.logger.sums), "counts": dict(self.logger.counts)},
            },
            "config": config_to_dict(self.cfg),
        }
        save_checkpoint(self.dir / FILENAME, payload)

    def _restore(self) -> None:
        data = load_checkpoint(self.dir / FILENAME)
        defaults = config_to_dict(Config())
        diffs = incompatibilities(data["config"], config_to_dict(self.cfg), defaults)
        if diffs:
            raise CheckpointError(
                f"cannot resume '{self.dir}': config differs from the checkpoint in "
                + ", ".join(diffs)
            )
        try:
            self.agent.load_state_dict(data["agent"])
            for k, opt in self.agent.opts.items():
                opt.load_state_dict(data["optimisers"][k])
            self.counters = Counters(**data["counters"])
            torch.set_rng_state(data["rng"]["torch"])
            self.rng.bit_generator.state = data["rng"]["numpy"]
            self.replay.rng.bit_generator.state = data["rng"]["replay"]
            if "cuda" in data["rng"] and torch.cuda.is_available():
                torch.cuda.set_rng_state_all(data["rng"]["cuda"])
        except (RuntimeError, KeyError, TypeError, ValueError) as exc:
            reason = str(exc).strip().splitlines()[0]
            raise CheckpointError(f"checkpoint in '{self.dir}' does not fit: {reason}") from None
        self.agent.nonfinite = self.counters.nonfinite
        self.replay.load(limit=self.counters.replay_steps)
        self.loop_state = data.get("loop", {})
        self.last_return = float(self.loop_state.get("last_return", math.nan))
        if self.counters.episode_steps:  # stopped inside an episode: it is not resumed
            self.counters.cut += 1
            self.counters.episode_steps = 0

    # ------------------------------------------------------------------ loop

    def _record(
        self, obs, action, reward, first, last, terminal, info=None
    ) -> dict[str, np.ndarray]:
        step = dict(self.spec.split(obs))
        if self.record_keys:  # oracle revisit keys for LVS targets on replayed windows
            key = (info or {}).get("revisit_key")
            if key is None:
                raise ValueError(
                    f"lvs.revisit=oracle needs info['revisit_key'], which {self.cfg.env.name} "
                    "does not provide"
                )
            step["revisit"] = np.int64(key_id(key))
        step["action"] = action
        step["reward"] = np.float32(reward)
        step["is_first"] = np.bool_(first)
        step["is_last"] = np.bool_(last)
        step["is_terminal"] = np.bool_(terminal)
        return step

    def _on_sigint(self, signum, frame) -> None:
        self.stop_requested = True

    def run(self) -> dict[str, Any]:
        """Train until ``train.steps`` environment steps, the deadline, an ``on_eval`` stop
        or Ctrl-C; returns the results summary."""
        t, c = self.cfg.train, self.counters
        ratio = t.train_ratio / (t.batch * t.length)
        previous = signal.signal(signal.SIGINT, self._on_sigint)
        bar = _progress(t.steps, c.env_steps, self.progress)
        start = time.perf_counter()
        self.run_start = start
        self.speed = Speed(start, c.env_steps, c.updates)
        last_log = (c.env_steps, c.updates, start)
        # A solved run stays solved on resume (set train.solve_at=null to train on).
        self.stop_requested = c.solved and t.solve_at is not None
        try:
            self._reset()  # on resume the interrupted episode is dropped
            while c.env_steps < t.steps and not self.stop_requested:
                self.agent.set_step(c.env_steps)  # schedules (LVS exploration)
                self._collect_step()
                # Train: train_ratio / (B * T) updates per environment step.
                if c.env_steps >= t.prefill and len(self.replay) >= t.length:
                    c.update_credit += ratio
                    while c.update_credit >= 1.0:
                        c.update_credit -= 1.0
                        self._update()
                # Evaluate, log, show progress.
                if t.eval_episodes and c.env_steps % t.eval_every == 0:
                    self._evaluate(start)
                if c.env_steps % t.log_every == 0:
                    last_log = self._log_metrics(last_log)
                if self.checkpoint_due and self.episode_length == 0:  # at an episode end
                    self.checkpoint()
                    self.checkpoint_due = False
                if self.deadline is not None and time.perf_counter() >= self.deadline:
                    self.stop_requested = True
                if bar is not None and (c.env_steps % 25 == 0 or self.stop_requested):
                    now = time.perf_counter()
                    self.speed.add(now, c.env_steps, c.updates)
                    bar.n = c.env_steps
                    bar.set_postfix_str(self._postfix(now), refresh=True)
            if self.final_due():
                self._evaluate(start, final=True)
        finally:
            signal.signal(signal.SIGINT, previous)
            c.wall_s += time.perf_counter() - start
            self.run_start = None
            c.nonfinite = self.agent.nonfinite
            self.checkpoint()
            if bar is not None:
                bar.close()
        results = self.results()
        atomic_write_json(self.dir / "results.json", results)
        self.logger.close()
        self.env.close()
        self.eval_env.close()
        return results

    def _reset(self) -> None:
        """Start a training episode: record its first step and reset the acting state."""
        c = self.counters
        obs, info = self.env.reset(
            seed=stream_seed(self.cfg.seed, TRAIN_EPISODE, c.episodes + c.cut)
        )
        self.obs = obs
        self.step = self._record(obs, self.zero_action, 0.0, True, False, False, info)
        self.carry = self.agent.initial_carry()
        self.fresh = True  # the next actor call starts from the initial model state
        self.episode_return, self.episode_length = 0.0, 0
        self.prefill_policy.reset()  # a held prefill action ends with its episode

    def _collect_step(self) -> None:
        """Act (uniformly at random during prefill), step the world, record the step."""
        agent, c = self.agent, self.counters
        self.replay.add(self.step)
        if c.env_steps < self.cfg.train.prefill:
            action = self.prefill_policy()
            model_action = agent.model_action(action)
            self.fresh = True
        else:
            action, model_action, self.carry = agent.act(
                self.spec.split(self.obs), self.fresh, self.carry
            )
            model_action = model_action[0].cpu().numpy()
            self.fresh = False
        self.obs, reward, terminated, truncated, info = self.env.step(action)
        c.env_steps += 1
        self.episode_return += float(reward)
        self.episode_length += 1
        done = terminated or truncated
        # A timeout is a truncation (the continue head learns true ends only), except for
        # ta, whose observation holds the time: there the timeout is a real termination.
        terminal = terminated or (truncated and self.cfg.train.method == "ta")
        self.step = self._record(self.obs, model_action, reward, False, done, terminal, info)
        if done:
            self.replay.add(self.step)
            c.episodes += 1
            self.last_return = self.episode_return
            self._log_episode(self.episode_return, self.episode_length, terminated)
            self._reset()

    def _postfix(self, now: float) -> str:
        """Live rates over the last minute, the last greedy return and an ETA from the
        current rate of the loop (updates included, prefill excluded once it is over)."""
        c, t = self.counters, self.cfg.train
        steps_per_s, updates_per_s = self.speed.rates()
        ret = "-" if math.isnan(self.last_greedy) else f"{self.last_greedy:.2f}"
        left = t.steps - c.env_steps
        if steps_per_s > 0 and left > 0:
            prefill_left = max(0, t.prefill - c.env_steps)
            trained_rate = self.speed.trained_rate(t.prefill)
            eta = prefill_left / steps_per_s + (left - prefill_left) / (trained_rate or steps_per_s)
            eta_text = _clock(eta)
        else:
            eta_text = "-"
        return (
            f"upd {c.updates} ({updates_per_s:.2f}/s), {steps_per_s:.1f} steps/s, "
            f"greedy {ret}, ETA {eta_text}"
        )

    def _update(self) -> None:
        c, t = self.counters, self.cfg.train
        batch = to_tensors(self.replay.sample(t.batch), self.device)
        metrics = self.agent.train_step(batch)
        c.updates += 1
        c.nonfinite = self.agent.nonfinite
        self.logger.accumulate(metrics)
        if c.updates % t.checkpoint_every == 0:
            self.checkpoint_due = True  # written at the next episode end

    def _log_episode(self, ret: float, length: int, terminated: bool) -> None:
        c = self.counters
        record = {
            "episode": c.episodes,
            "env_step": c.env_steps,
            "return": ret,
            "length": length,
            "terminated": bool(terminated),
            "success": self._success(ret),
        }
        self.logger.write("episodes", record, step=c.env_steps)

    def _success(self, ret: float) -> bool | None:
        if self.max_return is None:
            return None
        return bool(ret >= self.max_return - 1e-6)

    def final_due(self) -> bool:
        """The final evaluation is due (``TrainConfig.final_evaluation_due``); keyed by its
        env step, so a run resumed to more steps gets a new one there."""
        c = self.counters
        return self.cfg.train.final_evaluation_due(
            c.env_steps, c.solved, c.final_step == c.env_steps
        )

    def _evaluate(self, start: float, final: bool = False) -> None:
        """A greedy evaluation of ``train.eval_episodes`` episodes, or, ``final``, the
        final evaluation of ``train.final_episodes`` on a seed stream of its own (the same
        episodes whenever it runs, and the same for every method at one seed)."""
        c, t = self.counters, self.cfg.train
        if final:
            seed = stream_seed(self.cfg.seed, FINAL_EVALUATION)
            n = t.final_episodes
        else:
            seed = stream_seed(self.cfg.seed, EVALUATION, c.evals)
            n = t.eval_episodes
        began = time.perf_counter()
        result = evaluate(self.agent, self.eval_env, n, seed, self.cfg)
        eval_s = time.perf_counter() - began
        if final:
            c.final_step = c.env_steps
        else:
            c.evals += 1
        episodes = result["episodes"]
        returns = [e["return"] for e in episodes]
        successes = [self._success(r) for r in returns]
        record = {
            "env_step": c.env_steps,
            "update": c.updates,
            "mean_return": float(np.mean(returns)),
            "success_rate": None if None in successes else float(np.mean(successes)),
            "returns": returns,
            "lengths": [e["length"] for e in episodes],
            "eval_s": eval_s,
            "final": final,
        }
        keys = ("trap_states", "trap", "trap_states_held", "cycle_rate")
        for key in (*keys, "revisit_precision", "revisit_recall"):
            record[key] = result[key]
        record["revisit_pairs"] = result["revisit_pairs"]
        recall = record["revisit_recall"]
        if self.lvs_latent and recall is not None and recall < RECALL_WARNING:
            # A detector that misses most revisits silently turns LVS into revisit=off.
            warn(
                f"revisit recall {recall:.2f} < {RECALL_WARNING} at env step {c.env_steps}: "
                f"lvs.revisit={self.cfg.lvs.revisit} lvs.threshold={self.cfg.lvs.threshold} "
                "misses most revisits (see the world preset's detector setting)"
            )
        values = result["start_values"] or {}
        for key, value in values.items():  # v (dreamer, ta) or q_rv / q_lv per action (lvs)
            record[f"start_{key}"] = value
            if isinstance(value, list) and key in ("q_rv", "q_lv"):
                record[f"start_{key}_max"] = float(max(value))
        if "q_rv" in values:
            q = np.add(values["q_rv"], values["q_lv"])
            record["start_q_max"] = float(q.max())
        if not final and recording.due(self.cfg.record, c.evals):  # Rerun recording of it
            began = time.perf_counter()
            since = c.env_steps - t.eval_every * self.cfg.record.every
            path = recording.record_evaluation(
                self.dir, self.agent, self.eval_env, self.cfg, seed, c.env_steps, record, since
            )
            record["record_s"] = time.perf_counter() - began
            record["record_bytes"] = path.stat().st_size
        self.last_greedy = record["mean_return"]
        if not final and t.solve_at is not None and record["mean_return"] >= t.solve_at - 1e-9:
            self._confirm(record)
        record["wall_s"] = c.wall_s + time.perf_counter() - start
        self.logger.write("evals", record, step=c.env_steps)

    def _confirm(self, record: dict[str, Any]) -> None:
        """Confirm an evaluation at ``train.solve_at`` with ``train.confirm_episodes``
        greedy episodes of their own; stop training when confirmed. A failed
        confirmation lets training go on."""
        c, t = self.counters, self.cfg.train
        began = time.perf_counter()
        seed = stream_seed(self.cfg.seed, CONFIRMATION, c.confirmations)
        episodes = run_episodes(self.agent, self.eval_env, t.confirm_episodes, seed)
        c.confirmations += 1
        mean = float(np.mean([e["return"] for e in episodes]))
        record["confirm_mean"] = mean
        record["confirm_s"] = time.perf_counter() - began
        if mean >= t.solve_at - 1e-9:
            c.solved = True
            self.stop_requested = True

    def _log_metrics(self, last):
        c = self.counters
        now = time.perf_counter()
        steps0, updates0, t0 = last
        dt = max(now - t0, 1e-9)
        record = {
            "env_step": c.env_steps,
            "update": c.updates,
            "episodes": c.episodes,
            "last_return": self.last_return,
            "env_steps_per_s": (c.env_steps - steps0) / dt,
            "updates_per_s": (c.updates - updates0) / dt,
            "nonfinite_updates": c.nonfinite,
            "replay_steps": self.replay.steps,
        }
        record.update(self.logger.means())
        if hasattr(self.agent.behavior, "explore"):
            record["explore"] = float(self.agent.behavior.explore)
        self.logger.write("metrics", record, step=c.env_steps)
        return c.env_steps, c.updates, now

    def results(self) -> dict[str, Any]:
        """Final performance (mean return of the last ``final_window`` greedy evaluation
        episodes, as for the tabular agents) and the run's counters."""
        evals = read_jsonl(self.dir / "evals.jsonl")
        returns = [r for e in evals for r in e["returns"]][-self.cfg.train.final_window :]
        successes = [self._success(r) for r in returns]
        train = [e["return"] for e in read_jsonl(self.dir / "episodes.jsonl")]
        train = train[-self.cfg.train.final_window :]
        c = self.counters
        return {
            "env": self.cfg.env.name,
            "method": self.cfg.train.method,
            "seed": self.cfg.seed,
            "final_return": float(np.mean(returns)) if returns else None,
            "final_success_rate": (
                float(np.mean(successes)) if returns and None not in successes else None
            ),
            "final_window_episodes": len(returns),
            # The train.final_episodes evaluation of the final policy is in the window.
            "final_evaluated": c.final_step == c.env_steps,
            # The mean return of the last final_window training (exploring) episodes.
            "train_mean": float(np.mean(train)) if train else None,
            "env_steps": c.env_steps,
            "episodes": c.episodes,
            "updates": c.updates,
            "nonfinite_updates": c.nonfinite,
            "wall_s": c.wall_s,
            "completed": c.env_steps >= self.cfg.train.steps or c.solved,
            "solved": c.solved if self.cfg.train.solve_at is not None else None,
            "confirmations": [
                {k: e[k] for k in ("env_step", "update", "mean_return", "confirm_mean")}
                for e in evals
                if "confirm_mean" in e
            ],
        }


class Speed:
    """Env steps and updates per second over a sliding window of recent readings."""

    def __init__(self, now: float, steps: int, updates: int, window: float = 60.0):
        self.window = window
        self.readings: collections.deque[tuple[float, int, int]] = collections.deque()
        self.readings.append((now, steps, updates))
        self.first_trained: tuple[float, int] | None = None

    def add(self, now: float, steps: int, updates: int) -> None:
        if self.first_trained is None and updates > self.readings[0][2]:
            self.first_trained = (now, steps)
        self.readings.append((now, steps, updates))
        while len(self.readings) > 2 and now - self.readings[1][0] >= self.window:
            self.readings.popleft()

    def rates(self) -> tuple[float, float]:
        """``(env steps / s, updates / s)`` over the window."""
        (t0, s0, u0), (t1, s1, u1) = self.readings[0], self.readings[-1]
        dt = t1 - t0
        return ((s1 - s0) / dt, (u1 - u0) / dt) if dt > 0 else (0.0, 0.0)

    def trained_rate(self, prefill: int) -> float | None:
        """Env steps / s of the window once training runs (None before any update)."""
        if self.first_trained is None:
            return None
        t0, s0, _ = self.readings[0]
        if s0 < prefill:  # the window still holds prefill steps: use the trained part
            t0, s0 = self.first_trained
        t1, s1, _ = self.readings[-1]
        return (s1 - s0) / (t1 - t0) if t1 > t0 and s1 > s0 else None


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    return f"{h}:{rest // 60:02d}:{rest % 60:02d}" if h else f"{rest // 60}:{rest % 60:02d}"


def _progress(total: int, initial: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    # The postfix carries the rates and the ETA (tqdm's own would count the fast prefill).
    return tqdm(
        total=total,
        initial=initial,
        unit="step",
        dynamic_ncols=True,
        mininterval=0.5,
        bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}{postfix}]",
    )
