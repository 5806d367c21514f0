"""Multi-seed comparisons: one run folder per (world, method, gamma, seed), run on a local
process pool or on a Ray cluster, resumable, then reported (``report.py``).

Layout of a comparison folder ``DIR`` (``--out``)::

    DIR/compare.json                              the command, the job list, wall times
    DIR/{world}/{method}/gamma{g}/seed{s}/         one Dreamer run folder (train's layout)
    DIR/{world}/tabular-{method}/gamma{g}/seed{s}/ one tabular seed (``--tabular``)
    DIR/report.md, report.json, *.png              the report

Each run folder holds ``run.json``: who it is (``env``, ``family``, ``method``, ``gamma``,
``seed``) and its state (``queued``, ``running``, ``done``, ``interrupted``, ``failed``),
written atomically by the command and by the worker running it. A run is finished when its
``results.json`` says ``completed`` (and, for Dreamer, it has reached the job's steps);
``compare`` skips finished runs, resumes interrupted Dreamer runs from their checkpoint
(``checkpoint.pt``) and starts the rest from scratch.
"""

from __future__ import annotations

import dataclasses
import json
import multiprocessing as mp
import os
import shutil
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import worlds
from dreamer_lvs import tabular
from dreamer_lvs.config import (
    COMPARED,
    Config,
    config_to_dict,
    load_config,
    method_overrides,
    resolve_config,
    save_config,
    train_presets,
    unread_keys,
)
from dreamer_lvs.io import atomic_write_json
from dreamer_lvs.runs import read_results, read_status, write_tabular_evals, write_tabular_policies

FAMILIES = ("dreamer", "tabular")
STATES = ("queued", "running", "done", "interrupted", "failed")
ATTEMPTS = 2  # a failed run is retried once, then reported as failed


@dataclass(frozen=True)
class Job:
    """One run of a comparison: its identity, its resolved config and its folder."""

    env: str
    family: str  # dreamer or tabular
    method: str
    gamma: float
    seed: int
    cfg: Config
    run_dir: Path

    @property
    def name(self) -> str:
        """``cliff/lvs/gamma1/seed0``: the run folder relative to DIR."""
        return run_path(
            Path(), self.env, self.family, self.method, self.gamma, self.seed
        ).as_posix()

    def identity(self) -> dict[str, Any]:
        return {
            "env": self.env,
            "family": self.family,
            "method": self.method,
            "gamma": self.gamma,
            "seed": self.seed,
        }


def run_path(out: Path, env: str, family: str, method: str, gamma: float, seed: int) -> Path:
    """``out/{env}/{method}/gamma{g}/seed{s}``; tabular methods under ``tabular-{method}``."""
    folder = method if family == "dreamer" else f"tabular-{method}"
    return Path(out) / env / folder / f"gamma{gamma:g}" / f"seed{seed}"


# -------------------------------------------------------------------------- job list


@dataclass(frozen=True)
class Plan:
    """What ``dreamer-lvs compare`` was asked for (parsed command line)."""

    envs: Sequence[str]
    methods: Sequence[str] | None = None  # None: every method of the family
    seeds: int = 10
    first_seed: int = 0
    gammas: Sequence[float] | None = None  # None: the config's discount (tabular: 1.0)
    tabular: bool = False
    size: str | None = None
    obs: str | None = None  # None: pixels (as train), unless a --set says otherwise
    steps: int | None = None
    episodes: int | None = None
    device: str | None = None
    threads: int = 1
    config_files: Sequence[str] = ()
    overrides: Sequence[str] = ()


def oversubscription(runs: int, jobs: int, threads: int, cores: int) -> str | None:
    """A warning when the local runs at a time, times their threads, exceed the cores."""
    at_once = min(runs, jobs)
    if at_once * threads <= cores:
        return None
    return (
        f"{at_once} runs at a time x {threads} threads on {cores} cores: they share the "
        "cores (measured: 5 runs on 2 cores made 0.54 updates/s in all against 0.57 for 2)"
    )


def build_jobs(plan: Plan, out: str | Path) -> list[Job]:
    """Every (world, method, gamma, seed) of ``plan`` with its resolved config.

    All configs are resolved here, before any run starts, so a bad world, method, preset
    or ``--set`` fails at once (``ValueError`` / ``ConfigError``, one line).
    """
    family = "tabular" if plan.tabular else "dreamer"
    known = tabular.METHODS if plan.tabular else COMPARED
    methods = list(dict.fromkeys(plan.methods or known))
    for method in methods:
        if method not in known:
            kind = "tabular method" if plan.tabular else "method"
            raise ValueError(f"unknown {kind} '{method}' (known: {', '.join(known)})")
    envs = list(dict.fromkeys(worlds.spec(e).short for e in plan.envs))
    for override in plan.overrides:
        key = override.partition("=")[0].strip()
        if key in ("env.name", "train.method", "seed", "behavior.discount"):
            raise ValueError(
                f"use --env / --methods / --seeds / --gammas instead of --set {override}"
            )
    seeds = range(plan.first_seed, plan.first_seed + plan.seeds)
    jobs = []
    for env in envs:
        for method in methods:
            if plan.tabular:
                extra = [] if plan.episodes is None else [f"tabular.episodes={plan.episodes}"]
                cfg0 = resolve_config(env, list(plan.config_files), [*plan.overrides, *extra])
                tabular.make_env(cfg0).close()  # a bad layout fails before any worker starts
                gammas = plan.gammas or [1.0]
            else:
                presets = [*train_presets(env, plan.size), *plan.config_files]
                # Defaults first, then --set, then the explicit flags (as for train).
                base = [*([] if plan.obs else ["env.obs=pixels"]), f"train.threads={plan.threads}"]
                trained, arm_sets = method_overrides(method)  # lvs-off: lvs, revisit=off
                base += [*plan.overrides, *arm_sets, f"env.name={env}", f"train.method={trained}"]
                base += [] if plan.steps is None else [f"train.steps={plan.steps}"]
                base += [] if plan.device is None else [f"train.device={plan.device}"]
                base += [] if plan.obs is None else [f"env.obs={plan.obs}"]
                cfg0 = load_config(presets, base)
                gammas = plan.gammas or [cfg0.behavior.discount]
            for gamma in dict.fromkeys(gammas):
                for seed in seeds:
                    if plan.tabular:
                        cfg = dataclasses.replace(cfg0, seed=seed)
                    else:
                        cfg = load_config(
                            presets, [*base, f"seed={seed}", f"behavior.discount={gamma}"]
                        )
                    # Absolute: Ray workers on other nodes have another working folder.
                    path = run_path(Path(out).absolute(), env, family, method, gamma, seed)
                    jobs.append(Job(env, family, method, float(gamma), seed, cfg, path))
    return jobs


# ------------------------------------------------------------------- run state


def write_status(job: Job, state: str, **fields: Any) -> None:
    """Set the state of ``job`` in its ``run.json`` (merged with what is there)."""
    assert state in STATES, state
    data = {**read_status(job.run_dir), **job.identity(), **fields, "state": state}
    data["updated"] = time.time()
    atomic_write_json(job.run_dir / "run.json", data)


FREE_KEYS = ("logdir", "train.steps", "train.threads", "train.device", "train.compile")
"""Config keys a run may change between compare calls (more steps; where it runs)."""


def config_mismatch(job: Job) -> list[str]:
    """Dotted keys in which the ``config.yaml`` already in the job's folder differs from the
    job's config (keys missing from an older file count at their defaults), except
    :data:`FREE_KEYS` and the keys the job's method never reads (:func:`unread_keys`: a
    Dreamer run made before a world preset set ``lvs.tie`` is the same run);
    ``[]`` when the folder has no config yet."""
    path = job.run_dir / "config.yaml"
    if not path.is_file():
        return []
    saved, current = _leaves(config_to_dict(load_config([path]))), _leaves(config_to_dict(job.cfg))
    free = set(FREE_KEYS)
    if job.family == "dreamer":
        free |= unread_keys(job.cfg.train.method)
    keys = sorted(set(saved) | set(current))
    return [k for k in keys if k not in free and saved.get(k) != current.get(k)]


def _leaves(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out.update(_leaves(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def is_finished(job: Job) -> bool:
    """The run has completed: ``results.json`` says so (Dreamer: at the job's steps, with
    its final evaluation when ``train.final_episodes`` asks for one)."""
    results = read_results(job.run_dir)
    if not results or not results.get("completed"):
        return False
    if job.family == "dreamer":
        steps = results.get("env_steps", 0)
        # A run without its final evaluation resumes to run it (and nothing else).
        return steps >= job.cfg.train.steps and not job.cfg.train.final_evaluation_due(
            steps, bool(results.get("solved")), bool(results.get("final_evaluated"))
        )
    return True


def progress_of(job: Job) -> tuple[int, int] | None:
    """``(env steps done, env steps to do)`` of a running Dreamer run, from the tail of its
    ``metrics.jsonl``; None for tabular runs or before the first record."""
    if job.family != "dreamer":
        return None
    path = job.run_dir / "metrics.jsonl"
    try:
        with open(path, "rb") as f:
            f.seek(max(0, path.stat().st_size - 4096))
            lines = f.read().decode("utf-8", "replace").splitlines()
    except OSError:
        return None
    for line in reversed(lines):
        try:
            return int(json.loads(line)["env_step"]), job.cfg.train.steps
        except (ValueError, KeyError, TypeError):
            continue
    return None


# --------------------------------------------------------------------- one run


def run_job(job: Job) -> dict[str, Any]:
    """Run one job in this process: resume it from its checkpoint if it has one, else
    start it afresh. Returns ``{"name", "state", "final", "wall_s"}``; raises on failure
    (the backend retries once, then records the run as failed)."""
    start = time.perf_counter()
    attempts = int(read_status(job.run_dir).get("attempts", 0)) + 1
    write_status(job, "running", attempts=attempts, started=time.time(), error=None)
    if job.family == "tabular":
        final, completed = _run_tabular(job), True
    else:
        final, completed = _run_dreamer(job)
    state = "done" if completed else "interrupted"
    wall = time.perf_counter() - start
    write_status(job, state, final=final, wall_s=wall)
    return {"name": job.name, "state": state, "final": final, "wall_s": wall}


def _clear(run_dir: Path) -> None:
    """Remove what a run left without a checkpoint (all but ``run.json``)."""
    for path in run_dir.iterdir():
        if path.name == "run.json":
            continue
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        else:
            path.unlink()


def _run_dreamer(job: Job) -> tuple[float | None, bool]:
    from dreamer_lvs.trainer import Trainer

    resume = has_checkpoint(job)
    if not resume:
        _clear(job.run_dir)
    trainer = Trainer(job.cfg, job.run_dir, resume=resume, progress=False)
    save_config(job.cfg, job.run_dir / "config.yaml")
    results = trainer.run()
    return results["final_return"], bool(results["completed"])


def _run_tabular(job: Job) -> float:
    # The tabular command's own writers: the same evals.jsonl and policy pictures.
    _clear(job.run_dir)
    result = tabular.run_seed(job.cfg, job.method, job.gamma, job.seed)
    save_config(job.cfg, job.run_dir / "config.yaml")
    write_tabular_evals(job.run_dir, job.cfg, [result])
    write_tabular_policies(job.run_dir, job.cfg, [result])
    record = dataclasses.asdict(result)
    record.pop("train_returns")  # the per-evaluation means are in evals.jsonl
    atomic_write_json(job.run_dir / "results.json", {"env": job.env, **record, "completed": True})
    return result.final


# -------------------------------------------------------------------- progress


def steps_in_folder(job: Job) -> int:
    """Env steps an earlier call left in a Dreamer run's folder: the larger of
    ``metrics.jsonl``'s last record and the step a stopped run's ``results.json`` gives
    (up to ``log_every`` steps later); 0 for tabular runs and empty folders."""
    steps = progress_of(job)
    if steps is None:
        return 0
    stopped = (read_results(job.run_dir) or {}).get("env_steps", 0)
    return max(steps[0], stopped if isinstance(stopped, int) else 0)


def has_checkpoint(job: Job) -> bool:
    from dreamer_lvs.checkpoint import FILENAME

    return (job.run_dir / FILENAME).is_file()


def _done_fraction(job: Job) -> float:
    """The share of a run's env steps already in its folder (a resumed run), below 1. A
    run without a checkpoint starts again from scratch (its folder is cleared): 0."""
    if not has_checkpoint(job):
        return 0.0
    return min(steps_in_folder(job) / job.cfg.train.steps, 0.99)


class Progress:
    """A line per run as it changes state (and, while it runs, its steps every
    ``every`` seconds) and an overall tqdm bar in runs, with ETA, on stderr."""

    def __init__(self, jobs: list[Job], every: float = 30.0, quiet: bool = False):
        from tqdm import tqdm

        self.jobs, self.every, self.quiet = jobs, every, quiet
        self.state = {job.name: "queued" for job in jobs}
        # Steps a resumed run did before this call: on the bar from the start, but left
        # out of the rate (tqdm's average rate is (n - initial) / elapsed with smoothing
        # 0), so the ETA is not hours short while resumed runs report their first steps.
        self.fraction = {job.name: _done_fraction(job) for job in jobs}
        self.last_line = {job.name: 0.0 for job in jobs}
        self.attempt: dict[str, int] = {}
        self.bar = tqdm(
            total=len(jobs),
            initial=round(sum(self.fraction.values()), 6),
            smoothing=0,
            desc="compare",
            unit="run",
            file=sys.stderr,
            disable=quiet or not jobs,
            dynamic_ncols=True,
            bar_format="{l_bar}{bar}| {n:.1f}/{total} runs [{elapsed}<{remaining}{postfix}]",
        )
        for job in jobs:
            self.line(f"queued   {job.name}")
        self._postfix()

    def line(self, text: str) -> None:
        if not self.quiet:
            self.bar.write(text, file=sys.stderr)

    def warn(self, text: str) -> None:
        """A warning, shown with ``--quiet`` too."""
        self.bar.write(f"dreamer-lvs: warning: {text}", file=sys.stderr)

    def _postfix(self) -> None:
        counts = {s: 0 for s in STATES}
        for s in self.state.values():
            counts[s] += 1
        parts = {k: v for k, v in counts.items() if v and k != "queued"}
        self.bar.set_postfix(parts, refresh=True)

    def _advance(self, name: str, fraction: float) -> None:
        if fraction > self.fraction[name]:
            self.fraction[name] = fraction
            self.bar.update(round(sum(self.fraction.values()), 6) - self.bar.n)

    def started(self, job: Job, attempt: int = 1) -> None:
        self.state[job.name] = "running"
        self.last_line[job.name] = time.time()
        self.line(f"running  {job.name}" + (f"  (attempt {attempt})" * (attempt > 1)))
        self._postfix()

    def finished(self, job: Job, state: str, detail: str = "") -> None:
        self.state[job.name] = state
        # An interrupted run keeps the steps it did: counting it whole made the ETA
        # printed at a Ctrl-C hours short (two half-done runs read as two runs done).
        self._advance(job.name, _done_fraction(job) if state == "interrupted" else 1.0)
        self.line(f"{state:<8} {job.name}" + (f"  {detail}" if detail else ""))
        self._postfix()

    def poll(self, pending: Sequence[Job]) -> None:
        """Read ``run.json`` and ``metrics.jsonl`` of the runs not yet finished."""
        for job in pending:
            status = read_status(job.run_dir)
            attempt = int(status.get("attempts", 1) or 1)
            seen = self.attempt.get(job.name, 0)
            if status.get("state") == "running" and attempt > seen:
                self.attempt[job.name] = attempt
                self.started(job, attempt)
            if self.state[job.name] != "running":
                continue
            steps = progress_of(job)
            if steps is None:
                continue
            done, total = steps
            self._advance(job.name, min(done / total, 0.99))
            now = time.time()
            if now - self.last_line[job.name] >= self.every:
                self.last_line[job.name] = now
                self.line(f"running  {job.name}  {done}/{total} env steps ({done / total:.0%})")

    def close(self) -> None:
        self.bar.close()


# --------------------------------------------------------------------- backends


def _describe(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[-1] if text else ''}".strip().rstrip(":")


def run_local(
    jobs: list[Job],
    workers: int,
    on_done: Callable[[Job, dict[str, Any] | None, str | None], None],
    poll: Callable[[list[Job]], None],
    interval: float = 1.0,
    on_start: Callable[[Job, int], None] | None = None,
) -> None:
    """A process pool of ``workers`` spawned processes (in this process when 1); each run
    that raises is submitted once more, then reported failed through ``on_done``."""
    if not jobs:
        return
    if workers <= 1:
        for job in jobs:
            outcome, error = None, None
            for attempt in range(1, ATTEMPTS + 1):
                if on_start is not None:
                    on_start(job, attempt)
                try:
                    outcome, error = run_job(job), None
                    break
                except Exception as exc:  # noqa: BLE001 - recorded as a failed run
                    error = _describe(exc)
            on_done(job, outcome, error)
            if outcome is not None and outcome["state"] == "interrupted":
                raise KeyboardInterrupt  # Ctrl-C stopped the run: stop the comparison
        return
    _run_pool(jobs, min(workers, len(jobs)), on_done, poll, interval)


def _run_pool(
    jobs: list[Job],
    workers: int,
    on_done: Callable[[Job, dict[str, Any] | None, str | None], None],
    poll: Callable[[list[Job]], None],
    interval: float,
) -> None:
    """``run_local``'s pool of spawned processes; Ctrl-C lets running runs write their
    checkpoints, starts no queued one, then raises KeyboardInterrupt."""
    context = mp.get_context("spawn")
    stop = context.Event()  # set on Ctrl-C: a queued job then returns without starting
    pool = ProcessPoolExecutor(
        workers, mp_context=context, initializer=_set_stop_event, initargs=(stop,)
    )
    futures = {pool.submit(_run_unless_stopped, job): (job, 1) for job in jobs}
    try:
        while futures:
            done, _ = wait(futures, timeout=interval, return_when=FIRST_COMPLETED)
            for future in done:
                job, attempt = futures.pop(future)
                if future.cancelled():  # queued when the comparison stopped: not a failure
                    continue
                try:
                    outcome = future.result()
                except Exception as exc:  # noqa: BLE001 - retried, then recorded
                    if attempt < ATTEMPTS and not stop.is_set():
                        futures[pool.submit(_run_unless_stopped, job)] = (job, attempt + 1)
                    else:
                        on_done(job, None, _describe(exc))
                    continue
                if outcome is None:  # queued when the comparison stopped: never started
                    continue
                on_done(job, outcome, None)
                if outcome["state"] == "interrupted":
                    # A run stopped with SIGINT (Ctrl-C reaches every worker): start no
                    # more runs, let the running ones end, then stop like the 1-job path.
                    stop.set()  # (its worker set it already)
                    for pending in futures:
                        pending.cancel()
            poll([job for job, _ in futures.values()])
    except KeyboardInterrupt:
        stop.set()
        raise
    finally:
        # Without cancel_futures the pool's shutdown would run every queued job first.
        pool.shutdown(wait=True, cancel_futures=True)  # the running runs end, checkpointed
        if stop.is_set():  # record how they ended, or the call's summary would miss them
            _report_ended(futures, on_done)
    if stop.is_set():
        raise KeyboardInterrupt


def _report_ended(futures: dict, on_done: Callable) -> None:
    """After Ctrl-C and the pool's shutdown: report each run that ended meanwhile."""
    for future, (job, _) in futures.items():
        if not future.done() or future.cancelled() or future.exception() is not None:
            continue  # never started, or died: its run.json says how far it got
        if (outcome := future.result()) is not None:
            on_done(job, outcome, None)


_STOP: Any = None  # the comparison's stop event, in a pool worker


def _set_stop_event(event: Any) -> None:
    global _STOP
    _STOP = event


def _run_unless_stopped(job: Job) -> dict[str, Any] | None:
    """``run_job`` in a pool worker, or None, touching nothing, once the comparison has
    been stopped (jobs the pool had already handed to its call queue)."""
    if _STOP is not None and _STOP.is_set():
        return None
    outcome = run_job(job)
    if outcome["state"] == "interrupted" and _STOP is not None:
        _STOP.set()  # here, before this worker takes the next job off the call queue
    return outcome


def ray_available() -> bool:
    import importlib.util

    return importlib.util.find_spec("ray") is not None


def run_ray(
    jobs: list[Job],
    on_done: Callable[[Job, dict[str, Any] | None, str | None], None],
    poll: Callable[[list[Job]], None],
    address: str | None = None,
    num_cpus: int | None = None,
    cpus_per_run: float = 1.0,
    gpus_per_run: float = 0.0,
    interval: float = 1.0,
) -> None:
    """Each job a Ray task requesting ``cpus_per_run`` CPUs and ``gpus_per_run`` GPUs,
    retried once (``max_retries=1`` for a lost worker, ``retry_exceptions=True`` for an
    error), then reported failed through ``on_done``.

    With ``address`` None a local Ray instance (``num_cpus`` CPUs, no dashboard, bound to
    127.0.0.1) is started and shut down afterwards; otherwise the cluster at ``address``
    (``auto``: the one ``ray start`` made on this node) is joined. The run folders must
    lie on a file system every node sees.
    """
    import ray

    if not jobs:
        return
    if address is None:
        ray.init(
            num_cpus=num_cpus or os.cpu_count() or 1,
            include_dashboard=False,
            _node_ip_address="127.0.0.1",
            log_to_driver=False,
            configure_logging=False,
        )
    else:
        ray.init(address=address, log_to_driver=False, configure_logging=False)
    try:
        task = ray.remote(run_job).options(
            num_cpus=cpus_per_run,
            num_gpus=gpus_per_run,
            max_retries=ATTEMPTS - 1,
            retry_exceptions=True,
        )
        refs = {task.remote(job): job for job in jobs}
        while refs:
            done, _ = ray.wait(list(refs), num_returns=1, timeout=interval)
            for ref in done:
                job = refs.pop(ref)
                try:
                    on_done(job, ray.get(ref), None)
                except Exception as exc:  # noqa: BLE001 - RayTaskError, lost worker, ...
                    cause = getattr(exc, "cause", None)
                    on_done(job, None, _describe(cause if cause is not None else exc))
            poll(list(refs.values()))
    finally:
        ray.shutdown()


# ---------------------------------------------------------------------- compare


def compare(
    jobs: list[Job],
    out: str | Path,
    backend: str = "local",
    workers: int = 1,
    address: str | None = None,
    cpus_per_run: float = 1.0,
    gpus_per_run: float = 0.0,
    progress_every: float = 30.0,
    quiet: bool = False,
    options: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Run every unfinished job of ``jobs`` on ``backend`` and record the outcome.

    Finished runs are skipped; the others get ``run.json`` state ``queued`` first, then
    whatever their worker or the backend reports. ``DIR/compare.json`` keeps the union
    of every job list run into ``out`` and the wall time of each call.

    Returns:
        ``{"skipped", "done", "interrupted", "failed": [names], "wall_s"}``.
    """
    if backend not in ("local", "ray"):
        raise ValueError(f"unknown backend '{backend}' (known: local, ray)")
    out = Path(out)
    start = time.perf_counter()
    for job in jobs:  # never mix configurations in one folder, nor resume across them
        if keys := config_mismatch(job):
            shown = ", ".join(keys[:4]) + (", ..." if len(keys) > 4 else "")
            raise ValueError(
                f"run '{job.name}' in '{out}' was made with another config ({shown}); "
                "use another --out for this variant"
            )
    todo = [job for job in jobs if not is_finished(job)]
    names = {job.name for job in todo}
    skipped = [job.name for job in jobs if job.name not in names]
    for job in todo:
        job.run_dir.mkdir(parents=True, exist_ok=True)
        write_status(job, "queued", error=None, attempts=0)
    progress = Progress(todo, every=progress_every, quiet=quiet)
    if skipped and not quiet:
        progress.line(f"skipped  {len(skipped)} finished run(s)")
    for job in todo:  # e.g. a checkout that lacks the untracked checkpoints: say so
        if (lost := steps_in_folder(job)) and not has_checkpoint(job):
            progress.warn(f"{job.name} has no checkpoint: its {lost:,} env steps are redone")
    summary: dict[str, Any] = {"skipped": skipped, "done": [], "interrupted": [], "failed": []}

    def on_done(job: Job, outcome: dict[str, Any] | None, error: str | None) -> None:
        if outcome is None:
            write_status(job, "failed", error=error)
            summary["failed"].append(job.name)
            short = error if error is None or len(error) <= 160 else error[:157] + "..."
            progress.finished(job, "failed", short or "")
            return
        summary[outcome["state"]].append(job.name)
        final = outcome.get("final")
        detail = f"final {final:.3f}" if isinstance(final, float) else ""
        progress.finished(job, outcome["state"], f"{detail}  {outcome['wall_s']:.0f} s".strip())

    try:
        if backend == "ray":
            run_ray(
                todo,
                on_done,
                progress.poll,
                address=address,
                num_cpus=workers,
                cpus_per_run=cpus_per_run,
                gpus_per_run=gpus_per_run,
            )
        else:
            run_local(todo, workers, on_done, progress.poll, on_start=progress.started)
    finally:
        progress.close()
        summary["wall_s"] = time.perf_counter() - start
        _record(out, jobs, backend, options or {}, summary)
    return summary


def _record(out: Path, jobs: list[Job], backend: str, options: dict[str, Any], summary) -> None:
    """Merge this call's jobs and wall time into ``DIR/compare.json``."""
    path = out / "compare.json"
    try:
        previous = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        previous = {}
    known = {r["name"]: r for r in previous.get("jobs", []) if isinstance(r, dict) and "name" in r}
    for job in jobs:
        known[job.name] = {"name": job.name, **job.identity()}
    calls = list(previous.get("calls", []))
    now = time.time()
    calls.append(
        {
            "options": options,
            "backend": backend,
            "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(now - summary["wall_s"])),
            "wall_s": summary["wall_s"],
            "runs": len(jobs),
            "skipped": len(summary["skipped"]),
            "done": len(summary["done"]),
            "interrupted": len(summary["interrupted"]),
            "failed": len(summary["failed"]),
        }
    )
    atomic_write_json(path, {"jobs": list(known.values()), "calls": calls})
