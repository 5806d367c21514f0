"""Command line: ``dreamer-lvs envs`` and ``dreamer-lvs tabular`` (thin: parse, call, print).

Every bad input ends in one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import shutil
import signal
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

import worlds
from dreamer_lvs import runs, tabular
from dreamer_lvs.checkpoint import CheckpointError
from dreamer_lvs.config import (
    METHODS,
    Config,
    ConfigError,
    describe,
    load_config,
    resolve_config,
    save_config,
    train_presets,
)
from dreamer_lvs.envs import make_env
from dreamer_lvs.io import atomic_write_json, make_run_dir


class UsageError(ValueError):
    """A bad argument; the CLI prints it as one line and exits with code 2."""


class Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line (and exit code 2)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")


# -- argument types ----------------------------------------------------------------------
def _int_at_least(text: str, minimum: int, kind: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a {kind} integer, got '{text}'") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(f"expected a {kind} integer, got {value}")
    return value


def non_negative_int(text: str) -> int:
    return _int_at_least(text, 0, "non-negative")


def positive_int(text: str) -> int:
    return _int_at_least(text, 1, "positive")


def gamma_value(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        msg = f"gamma must be a number in (0, 1], got '{text}'"
        raise argparse.ArgumentTypeError(msg) from None
    if not 0.0 < value <= 1.0:  # also rejects nan
        raise argparse.ArgumentTypeError(f"gamma must lie in (0, 1], got {text}")
    return value


def split_list(values: list[str]) -> list[str]:
    """``["mc,ta", "lvs"]`` -> ``["mc", "ta", "lvs"]``."""
    return [v for item in values for v in item.split(",") if v]


# -- envs --------------------------------------------------------------------------------
def cmd_envs_check(args: argparse.Namespace) -> int:
    from dreamer_lvs import bench

    names = split_list(args.env) if args.env else [w.short for w in worlds.WORLDS]
    for name in names:
        worlds.spec(name)  # unknown names fail before any work
    frames = Path(args.frames)
    rows = bench.check(names, frames, seeds=args.seeds, steps=args.speed_steps)
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    for row in rows:
        print(
            f"{row['env']:<10} scripted return {row['scripted_return']:.2f} "
            f"(max {row['max_return']:g}; {row['scripted_solved']}/{row['seeds']} seeds at max)  "
            f"step+render 64x64: {row['steps_per_s']:.0f} steps/s  frame: {row['frame']}"
        )
    return 0


def cmd_envs(args: argparse.Namespace) -> int:
    if args.check:
        return cmd_envs_check(args)
    rows = []
    for world in worlds.WORLDS:
        spaces = {}
        for obs in ("vector", "pixels"):
            env = worlds.make(world.short, obs=obs)
            spaces[obs] = str(env.observation_space)
            action_space = str(env.action_space)
            env.close()
        rows.append(
            {
                "id": world.id,
                "short": world.short,
                "horizon": world.horizon,
                "max_return": world.max_return,
                "action_space": action_space,
                "observation_spaces": spaces,
                "description": world.description,
            }
        )
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    for row in rows:
        print(
            f"{row['id']}  ({row['short']})  horizon {row['horizon']}  "
            f"max return {row['max_return']:g}"
        )
        print(f"    {row['description']}")
        print(f"    actions: {row['action_space']}")
        for obs, space in row["observation_spaces"].items():
            print(f"    obs={obs}: {space}")
    return 0


# -- tabular -----------------------------------------------------------------------------
def _run_job(job: tuple[Config, str, float, int]) -> tabular.SeedResult:
    return tabular.run_seed(*job)


def cmd_tabular(args: argparse.Namespace) -> int:
    methods = list(dict.fromkeys(split_list(args.method)))
    gammas = list(dict.fromkeys(args.gamma))
    for method in methods:
        if method not in tabular.METHODS:
            raise UsageError(
                f"unknown tabular method '{method}' (known: {', '.join(tabular.METHODS)})"
            )
    overrides = list(args.set)
    if args.episodes is not None:
        overrides.append(f"tabular.episodes={args.episodes}")
    if args.logdir is not None:
        overrides.append(f"logdir={args.logdir}")
    if args.first_seed is not None:
        overrides.append(f"seed={args.first_seed}")
    cfg = resolve_config(args.env, args.config, overrides)
    # Fail fast on a bad layout or world argument, before any worker starts.
    tabular.make_env(cfg).close()
    seeds = list(range(cfg.seed, cfg.seed + args.seeds))
    jobs = [(cfg, m, g, s) for g in gammas for m in methods for s in seeds]
    run_dir = make_run_dir(cfg.logdir, cfg.env.name, "tabular-" + "-".join(methods), seeds[0])
    save_config(cfg, run_dir / "config.yaml")
    results = _run_parallel(jobs, args.jobs or os.cpu_count() or 1, quiet=args.json)
    runs.write_tabular_evals(run_dir, cfg, results)
    runs.write_tabular_policies(run_dir, cfg, results)
    table = []
    for gamma in gammas:
        for method in methods:
            group = sorted(
                (r for r in results if r.method == method and r.gamma == gamma),
                key=lambda r: r.seed,
            )
            table.append(tabular.aggregate(cfg.env.name, group))
    output = {"results": table, "run_dir": str(run_dir)}
    atomic_write_json(run_dir / "results.json", output)
    if args.json:
        print(json.dumps(output))
    else:
        print_table(table, cfg)
        print(run_dir)
    return 0


def _run_parallel(jobs: list, workers: int, quiet: bool) -> list[tabular.SeedResult]:
    from tqdm import tqdm

    workers = max(1, min(workers, len(jobs)))
    bar = tqdm(total=len(jobs), desc="tabular runs", unit="run", disable=quiet, file=sys.stderr)
    if workers == 1:
        results = []
        for job in jobs:
            results.append(_run_job(job))
            bar.update()
        bar.close()
        return results
    with ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn")) as pool:
        futures = [pool.submit(_run_job, job) for job in jobs]
        for _ in as_completed(futures):
            bar.update()
        results = [f.result() for f in futures]
    bar.close()
    return results


def print_table(table: list[dict], cfg: Config) -> None:
    print(
        f"{cfg.env.name}: final performance = mean return of the last "
        f"{cfg.tabular.final_window} greedy evaluation episodes; mean +- std over seeds"
    )
    header = (
        f"{'method':<6} {'gamma':>6} {'seeds':>5} {'final':>15} {'cv':>6} "
        f"{'train':>6} {'trapped':>8} {'trap evals':>10}"
    )
    print(header)
    for row in table:
        cv = "-" if row["cv"] is None else f"{row['cv']:.3f}"
        evals = row["trap_evals"]
        print(
            f"{row['method']:<6} {row['gamma']:>6g} {row['seeds']:>5} "
            f"{row['final_mean']:>7.3f} +- {row['final_std']:<5.3f} {cv:>6} "
            f"{row['train_mean']:>6.3f} {row['final_trap_seeds']:>8} {evals:>10}"
        )
        finals = " ".join(
            f"{p['seed']}:{p['final']:.2f}{'*' if p['final_trap'] else ''}" for p in row["per_seed"]
        )
        print(f"       per seed (* = final greedy policy holds a transient trap): {finals}")


# -- train / eval ------------------------------------------------------------------------
def _train_overrides(args: argparse.Namespace) -> list[str]:
    out = []
    for flag, key in (("seed", "seed"), ("steps", "train.steps"), ("device", "train.device")):
        value = getattr(args, flag)
        if value is not None:
            out.append(f"{key}={value}")
    if getattr(args, "obs", None) is not None:
        out.append(f"env.obs={args.obs}")
    if getattr(args, "logdir", None) is not None:
        out.append(f"logdir={args.logdir}")
    return out


def _run_folder(path: str) -> Path:
    run_dir = Path(path)
    if not (run_dir / "config.yaml").is_file():
        raise UsageError(f"'{path}' is not a run folder (no config.yaml)")
    return run_dir


def _resumed_run(args: argparse.Namespace) -> tuple[Config, Path]:
    """The config and folder of ``train --resume RUN_DIR``."""
    explicit = [
        f
        for f in ("env", "method", "size", "obs", "logdir", "config")
        if getattr(args, f) not in (None, [])
    ]
    if explicit:
        raise UsageError(f"--resume takes the run's own config; drop --{explicit[0]}")
    run_dir = _run_folder(args.resume)
    return load_config([run_dir / "config.yaml"], [*args.set, *_train_overrides(args)]), run_dir


def _new_run_config(args: argparse.Namespace) -> Config:
    """The resolved config of a fresh ``train``: presets, then flags and ``--set``."""
    world = worlds.spec(args.env or "cliff").short
    method = args.method or "lvs"
    if method not in METHODS:
        raise UsageError(f"unknown method '{method}' (known: {', '.join(METHODS)})")
    presets = [*train_presets(world, args.size), *args.config]
    for override in args.set:
        if override.partition("=")[0].strip() in ("env.name", "train.method"):
            raise UsageError(f"use --env / --method instead of --set {override}")
    obs_default = [] if args.obs else ["env.obs=pixels"]  # pixels first; --set wins
    solve = []
    if args.until_solved:
        from dreamer_lvs.to_result import THRESHOLDS

        if world not in THRESHOLDS:
            raise UsageError(
                f"--until-solved: no threshold for '{world}'; use --set train.solve_at=X"
            )
        solve = [f"train.solve_at={THRESHOLDS[world]}"]
    overrides = [
        *obs_default,
        *solve,
        *args.set,
        *_train_overrides(args),
        f"env.name={world}",
        f"train.method={method}",
    ]
    return load_config(presets, overrides)


def cmd_train(args: argparse.Namespace) -> int:
    from dreamer_lvs.trainer import Trainer

    if args.resume is not None:
        cfg, run_dir = _resumed_run(args)
    else:
        cfg = _new_run_config(args)
        run_dir = make_run_dir(cfg.logdir, cfg.env.name, cfg.train.method, cfg.seed)
    try:
        trainer = Trainer(cfg, run_dir, resume=args.resume is not None, progress=not args.quiet)
    except BaseException:
        # Bad input found while starting (a layout the world rejects, a missing CUDA
        # device): a fresh run leaves no folder behind.
        if args.resume is None:
            shutil.rmtree(run_dir, ignore_errors=True)
        raise
    save_config(cfg, run_dir / "config.yaml")
    _print_parameters(trainer.agent, file=sys.stderr)
    results = trainer.run()
    if results["final_return"] is not None and results.get("solved") is None:
        rate = results["final_success_rate"]
        print(
            f"final greedy return {results['final_return']:.3f} over the last "
            f"{results['final_window_episodes']} evaluation episodes"
            + (f", success rate {rate:.2f}" if rate is not None else "")
        )
    print(
        f"{results['env_steps']} env steps, {results['updates']} updates, "
        f"{results['wall_s']:.0f} s, {results['nonfinite_updates']} non-finite updates skipped"
    )
    if results.get("solved") is not None:
        done = results["confirmations"][-1] if results["solved"] else None
        print(
            f"solved: greedy {done['confirm_mean']:.3f} over {cfg.train.confirm_episodes} "
            f"confirmation episodes at {done['env_step']} env steps"
            if done
            else f"not solved: no evaluation confirmed train.solve_at={cfg.train.solve_at:g}"
        )
    if cfg.record.every and any((run_dir / "recordings").glob("*.rrd")):
        print(f"watch it: dreamer-lvs replay {run_dir}")
    print(run_dir)
    return 0


def _print_parameters(agent, file) -> None:
    counts = agent.parameter_counts()
    parts = ", ".join(f"{k} {v / 1e6:.3f}M" for k, v in counts.items() if k != "total")
    print(f"parameters: {counts['total'] / 1e6:.3f}M ({parts})", file=file)


def cmd_eval(args: argparse.Namespace) -> int:
    from dreamer_lvs.checkpoint import FILENAME, load_checkpoint
    from dreamer_lvs.evaluation import evaluate
    from dreamer_lvs.trainer import build_agent, setup_torch, world_max_return

    run_dir = _run_folder(args.run_dir)
    overrides = [f"train.device={args.device}"] if args.device else []
    cfg = load_config([run_dir / "config.yaml"], overrides)
    data = load_checkpoint(run_dir / FILENAME)
    device = setup_torch(cfg)
    env = make_env(cfg)
    agent = build_agent(cfg, env, device)
    try:
        agent.load_state_dict(data["agent"])
    except RuntimeError as exc:
        msg = str(exc).splitlines()[0]
        raise UsageError(f"checkpoint does not fit the run's config: {msg}") from None
    agent.eval()
    result = evaluate(agent, env, args.episodes, args.seed, cfg)
    if args.record:
        from dreamer_lvs.recording import record_evaluation

        step = int(data.get("counters", {}).get("env_steps", 0))
        tag = f"{step:08d}-eval-s{args.seed}"
        path = record_evaluation(run_dir, agent, env, cfg, args.seed, step, None, -1, tag)
        print(f"recording: {path}", file=sys.stderr)
    env.close()
    episodes = result["episodes"]
    returns = np.array([e["return"] for e in episodes])
    best = world_max_return(cfg.env.name)
    success = None if best is None else float(np.mean(returns >= best - 1e-6))
    out = {
        "mean_return": float(returns.mean()),
        "std_return": float(returns.std()),
        "success_rate": success,
        "episodes": len(episodes),
        "trap_states": result["trap_states"],
        "trap_states_held": result["trap_states_held"],
        "cycle_rate": result["cycle_rate"],
        "revisit_precision": result["revisit_precision"],
        "revisit_recall": result["revisit_recall"],
        "start_values": result["start_values"],
    }
    if args.json:
        print(json.dumps(out))
    else:
        rate = "n/a" if success is None else f"{success:.2f}"
        traps = "n/a" if out["trap_states"] is None else str(out["trap_states"])
        if out["trap_states_held"] is not None:
            traps += f" ({out['trap_states_held']} held)"
        cycles = "n/a" if out["cycle_rate"] is None else f"{out['cycle_rate']:.2f}"
        print(
            f"{cfg.env.name}: greedy return {out['mean_return']:.3f} +- {out['std_return']:.3f}"
            f" over {len(episodes)} episodes, success rate {rate}, trap states {traps},"
            f" cycle rate {cycles}"
        )
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    from dreamer_lvs import viewer

    try:
        viewer.recording_files(args.paths)  # one clear line for a bad path, exit 2
    except ValueError as err:
        raise UsageError(str(err)) from None
    return viewer.replay(args.paths, args.episode, args.web, args.port, args.grpc_port)


def cmd_to_result(args: argparse.Namespace) -> int:
    from dreamer_lvs import to_result

    if args.env is None:
        raise UsageError("--to-result needs --env WORLD")
    world = worlds.spec(args.env).short
    method = args.method
    if method not in METHODS:
        raise UsageError(f"unknown method '{method}' (known: {', '.join(METHODS)})")
    threshold = args.threshold
    if threshold is None:
        if world not in to_result.THRESHOLDS:
            raise UsageError(f"no default threshold for '{world}': give --threshold")
        threshold = to_result.THRESHOLDS[world]
    if not args.limit > 0:
        raise UsageError(f"--limit must be positive seconds, got {args.limit:g}")
    for override in args.set:
        key = override.partition("=")[0].strip()
        if key in ("env.name", "train.method", "seed"):
            raise UsageError(f"use --env / --method / --first-seed instead of --set {override}")
    overrides = ["env.obs=pixels", *args.set]
    load_config(train_presets(world), overrides)  # bad overrides fail here
    jobs = [
        to_result.Job(world, method, seed, threshold, args.limit, tuple(args.set), args.logdir)
        for seed in range(args.first_seed, args.first_seed + args.seeds)
    ]

    def done(result):
        if not args.json:
            state = "solved" if result.get("solved") else "not solved"
            print(
                f"seed {result['seed']}: {state} in {result['wall_s']:.0f} s "
                f"({result.get('stopped_by', result.get('error'))})",
                file=sys.stderr,
            )

    # Each seed's process gets its share of the cores: more threads than cores stall.
    threads = args.threads or max(1, (os.cpu_count() or 1) // args.jobs)
    results = to_result.run(jobs, args.jobs, threads, on_done=done)
    payload = {"results": results, "summary": to_result.summary(results)}
    if args.out:
        atomic_write_json(args.out, payload)
    if args.json:
        keys = to_result.RESULT_KEYS
        print(json.dumps({"results": [{k: r.get(k) for k in keys} for r in results]}))
    else:
        print(to_result.table(results))
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    if args.to_result:
        return cmd_to_result(args)
    from dreamer_lvs import bench

    if args.worlds:
        rows = [
            {"env": w.short, "steps_per_s": bench.step_render_speed(w.short)} for w in worlds.WORLDS
        ]
        if args.json:
            print(json.dumps(rows))
        else:
            for row in rows:
                print(f"{row['env']:<10} step + render 64x64: {row['steps_per_s']:.0f} steps/s")
        return 0
    sizes = split_list(args.size)
    for size in sizes:
        train_presets("cliff", size)  # unknown sizes fail here
    load_config(train_presets("cliff", sizes[0]), args.set)  # bad overrides too
    rows = bench.run(sizes, args.device, args.set, args.updates, args.threads)
    if args.json:
        keys = (
            "size",
            "device",
            "updates_per_s",
            "env_steps_per_s",
            "peak_rss_mb",
            "flops_per_update",
            "peak_fraction",
        )
        out = [
            {k: r[k] for k in keys} | {"extra": {k: v for k, v in r.items() if k not in keys}}
            for r in rows
        ]
        print(json.dumps(out[0] if len(out) == 1 else out))
        return 0
    for r in rows:
        print(
            f"{r['size']:<7} {r['device']:<5} {r['precision']}  batch {r['batch'][0]}x"
            f"{r['batch'][1]} {r['image_size']}px  {r['parameters'] / 1e6:.2f}M params  "
            f"{r['updates_per_s']:.3f} updates/s ({r['s_per_update']:.2f} s/update)  "
            f"{r['env_steps_per_s']:.2f} env steps/s  peak {r['peak_rss_mb']:.0f} MB  "
            f"{r['flops_per_update'] / 1e9:.0f} GFLOP/update = {r['peak_fraction']:.0%} of "
            f"{r['peak_flops'] / 1e9:.0f} GFLOP/s peak"
        )
    return 0


# -- compare / report --------------------------------------------------------------------
def cmd_compare(args: argparse.Namespace) -> int:
    from dreamer_lvs import compare, report

    if args.tabular:
        for flag in ("steps", "size", "obs", "device"):
            if getattr(args, flag) is not None:
                raise UsageError(f"--{flag} does not apply to --tabular (use --episodes)")
    elif args.episodes is not None:
        raise UsageError("--episodes applies to --tabular only (use --steps)")
    if args.backend == "ray" and not compare.ray_available():
        raise UsageError('--backend ray needs Ray: pip install "dreamer-lvs[ray]"')
    if args.address is not None and args.backend != "ray":
        raise UsageError("--address needs --backend ray")
    if not args.gpu_fraction > 0:
        raise UsageError(f"--gpu-fraction must be positive, got {args.gpu_fraction}")
    jobs_count = args.jobs or os.cpu_count() or 1
    threads = args.threads or (
        max(1, (os.cpu_count() or 1) // jobs_count) if args.backend == "local" else 1
    )
    plan = compare.Plan(
        envs=split_list(args.env),
        methods=split_list(args.methods) if args.methods else None,
        seeds=args.seeds,
        first_seed=args.first_seed,
        gammas=list(dict.fromkeys(args.gammas)) if args.gammas else None,
        tabular=args.tabular,
        size=args.size,
        obs=args.obs,
        steps=args.steps,
        episodes=args.episodes,
        device=args.device,
        threads=threads,
        config_files=args.config,
        overrides=args.set,
    )
    jobs = compare.build_jobs(plan, args.out)
    cuda = (args.device or "").startswith("cuda")
    if args.backend == "local" and not cuda:
        todo = sum(not compare.is_finished(job) for job in jobs)
        warning = compare.oversubscription(todo, jobs_count, threads, os.cpu_count() or 1)
        if warning is not None:
            print(f"dreamer-lvs: warning: {warning}", file=sys.stderr)
    summary = compare.compare(
        jobs,
        args.out,
        backend=args.backend,
        workers=jobs_count,
        address=args.address,
        cpus_per_run=threads,
        gpus_per_run=args.gpu_fraction if cuda else 0.0,
        progress_every=args.progress_every,
        quiet=args.quiet,
        options={k: v for k, v in vars(args).items() if k != "func"},
    )
    path = report.write_report(args.out)
    table = json.loads((path.parent / "report.json").read_text(encoding="utf-8"))
    print("\n".join(report.markdown_table(table)))
    print(
        f"{len(jobs)} runs: {len(summary['skipped'])} already finished, {len(summary['done'])} "
        f"done, {len(summary['interrupted'])} interrupted, {len(summary['failed'])} failed; "
        f"{summary['wall_s']:.0f} s"
    )
    print(path)
    return 1 if summary["failed"] else 0


def cmd_report(args: argparse.Namespace) -> int:
    from dreamer_lvs import report

    if not Path(args.dir).is_dir():
        raise UsageError(f"'{args.dir}' is not a folder")
    path = report.write_report(args.dir)
    print(path)
    return 0


def config_keys_help() -> str:
    """The config keys, their types, defaults and help, for ``--help`` epilogs."""
    lines = ["config keys (--set KEY=VALUE):"]
    for key, type_name, default, text in describe(Config):
        lines.append(f"  {key:<22} {type_name:<12} default {default!r:<8} {text}")
    return "\n".join(lines)


# -- parser ------------------------------------------------------------------------------
def _add_presets(parser: argparse.ArgumentParser, config_help: str | None, set_help: str) -> None:
    """``--config YAML`` (when ``config_help`` is given) and ``--set KEY=VALUE``, repeatable."""
    if config_help is not None:
        parser.add_argument(
            "--config", action="append", default=[], metavar="YAML", help=config_help
        )
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help=set_help)


def _add_envs_parser(sub) -> None:
    envs = sub.add_parser("envs", help="list every registered world")
    envs.add_argument("--json", action="store_true", help="print a JSON list")
    envs.add_argument(
        "--check",
        action="store_true",
        help="run each world's scripted policy (10 seeds) and time step + render at 64x64",
    )
    envs.add_argument("--env", nargs="+", default=None, help="with --check: these worlds only")
    envs.add_argument("--seeds", type=positive_int, default=10, help="--check seeds (10)")
    envs.add_argument(
        "--speed-steps", type=positive_int, default=2000, help="--check timed steps (2000)"
    )
    envs.add_argument(
        "--frames", default="logs/frames", help="--check: folder for one PNG frame per world"
    )
    envs.set_defaults(func=cmd_envs)


def _add_bench_parser(sub) -> None:
    bench = sub.add_parser(
        "bench",
        help="speed of the Dreamer update and loop per size, of the worlds, or time to result",
        description="Per size preset, in a fresh process: gradient updates per second, "
        "environment steps per second in the full training loop, peak memory, FLOPs per "
        "update and the achieved fraction of the measured matrix-product peak.",
    )
    bench.add_argument("--size", nargs="+", default=["xs"], help="size presets (xs)")
    bench.add_argument("--device", default="auto", help="auto (default), cpu, cuda")
    bench.add_argument("--updates", type=positive_int, default=12, help="timed updates (12)")
    bench.add_argument(
        "--threads",
        type=non_negative_int,
        default=0,
        help="torch threads (0: all cores; --to-result: the cores divided by --jobs)",
    )
    bench.add_argument("--worlds", action="store_true", help="benchmark the worlds instead")
    bench.add_argument("--json", action="store_true", help="print JSON")
    bench.add_argument(
        "--to-result",
        action="store_true",
        help="time to a solved, confirmed greedy policy per seed (with --env, --method)",
    )
    bench.add_argument("--env", default=None, help="--to-result: the world")
    bench.add_argument("--method", default="lvs", help="--to-result: dreamer, ta or lvs (lvs)")
    bench.add_argument("--seeds", type=positive_int, default=3, help="--to-result: seeds (3)")
    bench.add_argument(
        "--first-seed", type=non_negative_int, default=0, help="--to-result: first seed (0)"
    )
    bench.add_argument(
        "--jobs", type=positive_int, default=1, help="--to-result: seeds at a time (1)"
    )
    bench.add_argument(
        "--limit",
        type=float,
        default=3600.0,
        help="--to-result: wall seconds per seed, start-up included (3600)",
    )
    bench.add_argument(
        "--threshold",
        type=float,
        default=None,
        help="--to-result: greedy mean return that counts as solved (Table IV LVS - 5%%)",
    )
    bench.add_argument(
        "--logdir", default=None, help="--to-result: keep the run folders here (default: none)"
    )
    bench.add_argument("--out", default=None, help="--to-result: also write the JSON here")
    _add_presets(bench, None, "config override applied to every size (repeatable)")
    bench.set_defaults(func=cmd_bench)


def _add_tabular_parser(sub) -> None:
    tab = sub.add_parser(
        "tabular",
        help="tabular Monte Carlo control: mc / ta / lvs on a grid world",
        description="Every-visit Monte Carlo control with epsilon-greedy exploration "
        "(vanilla mc, time-aware ta, last-visit sampling lvs) on a grid world, several "
        "seeds in parallel; prints final performance, CV and transient-trap counts.",
        epilog=config_keys_help(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    tab.add_argument("--env", default="cliff", help="world: cliff or gathering (default cliff)")
    tab.add_argument(
        "--method",
        nargs="+",
        default=["mc", "ta", "lvs"],
        help="methods, space- or comma-separated (default: mc ta lvs)",
    )
    tab.add_argument(
        "--gamma",
        nargs="+",
        type=gamma_value,
        default=[1.0],
        help="discount factors in (0, 1] (default 1.0); several give a sweep",
    )
    tab.add_argument("--seeds", type=positive_int, default=10, help="number of seeds (10)")
    tab.add_argument(
        "--first-seed",
        type=non_negative_int,
        default=None,
        help="first seed of the range (default: the config key seed, 0)",
    )
    tab.add_argument(
        "--episodes",
        type=positive_int,
        default=None,
        help="training episodes per seed (default: the world preset)",
    )
    tab.add_argument(
        "--jobs",
        type=positive_int,
        default=None,
        help="parallel processes (default: the core count)",
    )
    tab.add_argument("--logdir", default=None, help="output folder (default: logs)")
    _add_presets(
        tab,
        "extra YAML preset, merged after the defaults (repeatable)",
        "config override, e.g. --set tabular.lr=0.05 (repeatable)",
    )
    tab.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    tab.set_defaults(func=cmd_tabular)


def _add_train_parser(sub) -> None:
    tr = sub.add_parser(
        "train",
        help="train Dreamer on a world (pixels or vectors)",
        description="Train a Dreamer agent; creates one run folder inside --logdir and "
        "prints its path as the last line. Presets merge in order: defaults, world, size, "
        "method, --config files, then --set overrides.",
        epilog=config_keys_help(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    tr.add_argument("--env", default=None, help="world short name or id (default cliff)")
    tr.add_argument("--method", default=None, help=f"one of {', '.join(METHODS)} (lvs)")
    tr.add_argument(
        "--obs",
        choices=("pixels", "vector"),
        default=None,
        help="observations (default pixels; this flag wins over env.obs in config files)",
    )
    tr.add_argument(
        "--size",
        default=None,
        help="size preset over the world preset: tiny, small, xs, medium, large (none)",
    )
    tr.add_argument("--seed", type=non_negative_int, default=None, help="random seed (0)")
    tr.add_argument("--steps", type=positive_int, default=None, help="environment steps")
    tr.add_argument("--logdir", default=None, help="folder for run folders (logs)")
    tr.add_argument("--device", default=None, help="auto (default), cpu, cuda, cuda:N")
    tr.add_argument("--resume", default=None, metavar="RUN_DIR", help="continue a run")
    tr.add_argument("--quiet", action="store_true", help="no progress bar")
    tr.add_argument(
        "--until-solved",
        action="store_true",
        help="stop at the first confirmed solve (train.solve_at = Table IV's LVS value less 5%%)",
    )
    _add_presets(
        tr,
        "extra YAML preset (repeatable)",
        "config override, e.g. --set behavior.discount=0.997 (repeatable)",
    )
    tr.set_defaults(func=cmd_train)


def _add_eval_parser(sub) -> None:
    ev = sub.add_parser("eval", help="greedy evaluation of a trained run")
    ev.add_argument("run_dir", metavar="RUN_DIR", help="a run folder made by train")
    ev.add_argument("--episodes", type=positive_int, default=10, help="episodes (10)")
    ev.add_argument("--seed", type=non_negative_int, default=0, help="first episode seed (0)")
    ev.add_argument("--device", default=None, help="auto, cpu, cuda (default: the run's)")
    ev.add_argument("--json", action="store_true", help="print one JSON object")
    ev.add_argument(
        "--record",
        action="store_true",
        help="also write a Rerun recording (record.episodes episodes) to RUN_DIR/recordings/",
    )
    ev.set_defaults(func=cmd_eval)


def _add_compare_parser(sub) -> None:
    cmp = sub.add_parser(
        "compare",
        help="multi-seed Dreamer vs TA vs LVS (or tabular) comparison, local or on Ray",
        description="Every (world, method, gamma, seed) is its own run folder "
        "DIR/{world}/{method}/gamma{g}/seed{s}; finished runs are skipped, interrupted ones "
        "resumed from their checkpoints; the report (report.md, report.json, figures) is "
        "written into DIR at the end. Exit code 1 when a run failed after its retry.",
        epilog=config_keys_help(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    cmp.add_argument("--env", nargs="+", default=["cliff"], help="worlds (default cliff)")
    cmp.add_argument(
        "--methods",
        "--method",
        nargs="+",
        default=None,
        help=(
            "methods, space- or comma-separated (default dreamer ta lvs lvs-off; lvs-off is "
            "lvs with lvs.revisit=off; --tabular: mc ta lvs)"
        ),
    )
    cmp.add_argument("--seeds", type=positive_int, default=10, help="seeds per method (10)")
    cmp.add_argument("--first-seed", type=non_negative_int, default=0, help="first seed (0)")
    cmp.add_argument(
        "--gammas",
        "--gamma",
        nargs="+",
        type=gamma_value,
        default=None,
        help="discounts in (0, 1]; several give the sweep (default: the config's, 1.0)",
    )
    cmp.add_argument("--tabular", action="store_true", help="compare the tabular methods")
    cmp.add_argument(
        "--size", default=None, help="size preset over the world presets (none: the world's)"
    )
    cmp.add_argument("--obs", choices=("pixels", "vector"), default=None, help="(pixels)")
    cmp.add_argument("--steps", type=positive_int, default=None, help="env steps per run")
    cmp.add_argument(
        "--episodes", type=positive_int, default=None, help="--tabular: episodes per seed"
    )
    cmp.add_argument("--out", default="logs/compare", help="comparison folder DIR")
    cmp.add_argument("--backend", choices=("local", "ray"), default="local", help="(local)")
    cmp.add_argument(
        "--jobs",
        type=positive_int,
        default=None,
        help="local: parallel processes; ray without --address: CPUs of the local Ray "
        "(default: the core count)",
    )
    cmp.add_argument(
        "--threads",
        type=positive_int,
        default=None,
        help="torch threads (and Ray CPUs) per run (local: cores / jobs; ray: 1)",
    )
    cmp.add_argument("--device", default=None, help="auto (default), cpu, cuda")
    cmp.add_argument("--address", default=None, help="Ray cluster address (e.g. auto)")
    cmp.add_argument(
        "--gpu-fraction",
        type=float,
        default=0.25,
        help="ray with --device cuda: GPU share each run requests (0.25)",
    )
    cmp.add_argument(
        "--progress-every", type=float, default=30.0, help="seconds between progress lines (30)"
    )
    cmp.add_argument("--quiet", action="store_true", help="no progress lines or bar")
    _add_presets(
        cmp, "extra YAML preset (repeatable)", "config override for every run (repeatable)"
    )
    cmp.set_defaults(func=cmd_compare)


def _add_report_parser(sub) -> None:
    rep = sub.add_parser("report", help="(re)write the report of a compare folder")
    rep.add_argument("dir", metavar="DIR", help="a folder made by compare")
    rep.set_defaults(func=cmd_report)


def _add_replay_parser(sub) -> None:
    rp = sub.add_parser(
        "replay",
        help="open Rerun recordings (native viewer, or the web viewer on 127.0.0.1)",
        description="Open the recordings of runs (RUN_DIR/recordings/*.rrd) or .rrd files, "
        "each run as its own recording. The native viewer opens where a display exists; "
        "otherwise, or with --web, the web viewer is served on 127.0.0.1 and its URL printed.",
    )
    rp.add_argument("paths", nargs="+", metavar="RUN_DIR|FILE.rrd", help="runs or recordings")
    rp.add_argument(
        "--episode", type=non_negative_int, default=None, help="lay out episode K (default 0)"
    )
    rp.add_argument("--web", action="store_true", help="serve the web viewer on 127.0.0.1")
    rp.add_argument("--port", type=positive_int, default=9090, help="web viewer port (9090)")
    rp.add_argument(
        "--grpc-port", type=positive_int, default=9876, help="recording server port (9876)"
    )
    rp.set_defaults(func=cmd_replay)


def build_parser() -> Parser:
    parser = Parser(
        prog="dreamer-lvs",
        description=(
            "Dreamer with last-visit sampling (LVS): undiscounted RL without transient traps."
        ),
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_envs_parser(sub)
    _add_bench_parser(sub)
    _add_tabular_parser(sub)
    _add_train_parser(sub)
    _add_eval_parser(sub)
    _add_compare_parser(sub)
    _add_report_parser(sub)
    _add_replay_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    # A shell without job control starts `cmd &` with SIGINT ignored, and Python then
    # keeps it ignored: `kill -INT` would not stop a comparison run that way.
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        return args.func(args)
    except (UsageError, ConfigError, CheckpointError, ValueError, OSError) as err:
        print(f"dreamer-lvs: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("dreamer-lvs: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
