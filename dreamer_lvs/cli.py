"""Command line: ``dreamer-lvs envs`` and ``dreamer-lvs tabular`` (thin: parse, call, print).

Every bad input ends in one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

import worlds
from dreamer_lvs import tabular
from dreamer_lvs.config import (
    Config,
    ConfigError,
    default_presets,
    describe,
    load_config,
    save_config,
)
from dreamer_lvs.io import atomic_write_bytes, atomic_write_json, atomic_write_text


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


def resolve_config(world: str, config_files: list[str], overrides: list[str]) -> Config:
    """Presets (defaults, world, then the user's files), then ``--set`` overrides."""
    name = worlds.spec(world).short
    for override in overrides:
        key, _, value = override.partition("=")
        if key.strip() == "env.name" and value.strip() not in (name, worlds.spec(world).id):
            raise UsageError(f"use --env to choose the world, not --set {override}")
    presets = [*default_presets(name), *config_files]
    return load_config(presets, [*overrides, f"env.name={name}"])


def make_run_dir(logdir: str, world: str, method: str, seed: int) -> Path:
    """``{logdir}/{world}__{method}__{seed}__{time}``, made unique, created."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    base = Path(logdir) / f"{world}__{method}__{seed}__{stamp}"
    path, k = base, 1
    while path.exists():
        path, k = Path(f"{base}-{k}"), k + 1
    path.mkdir(parents=True)
    return path


# -- envs --------------------------------------------------------------------------------
def cmd_envs(args: argparse.Namespace) -> int:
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
    _write_evals(run_dir, cfg, results)
    _write_policies(run_dir, cfg, results)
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


def _write_evals(run_dir: Path, cfg: Config, results: list[tabular.SeedResult]) -> None:
    """``evals.jsonl``: one line per evaluation, with the mean training return since the
    previous one (the learning curves)."""
    every = cfg.tabular.eval_every
    lines = []
    for r in results:
        for e in r.evals:
            window = r.train_returns[max(0, e["episode"] - every) : e["episode"]]
            lines.append(
                json.dumps(
                    {
                        "method": r.method,
                        "gamma": r.gamma,
                        "seed": r.seed,
                        **e,
                        "train_return": float(np.mean(window)),
                    }
                )
            )
    atomic_write_text(run_dir / "evals.jsonl", "\n".join(lines) + "\n")


def _write_policies(run_dir: Path, cfg: Config, results: list[tabular.SeedResult]) -> None:
    """``policies/{method}__g{gamma}__s{seed}.png``: each final greedy policy, traps ringed."""
    import cv2

    env = tabular.make_env(cfg)
    for r in results:
        img = cv2.cvtColor(tabular.policy_png(env, r), cv2.COLOR_RGB2BGR)
        ok, data = cv2.imencode(".png", img)
        if ok:
            atomic_write_bytes(
                run_dir / "policies" / f"{r.method}__g{r.gamma:g}__s{r.seed}.png", data.tobytes()
            )
    env.close()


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


def config_keys_help() -> str:
    """The config keys, their types, defaults and help, for ``--help`` epilogs."""
    lines = ["config keys (--set KEY=VALUE):"]
    for key, type_name, default, text in describe(Config):
        lines.append(f"  {key:<22} {type_name:<12} default {default!r:<8} {text}")
    return "\n".join(lines)


# -- parser ------------------------------------------------------------------------------
def build_parser() -> Parser:
    parser = Parser(
        prog="dreamer-lvs",
        description=(
            "Dreamer with last-visit sampling (LVS): undiscounted RL without transient traps."
        ),
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    envs = sub.add_parser("envs", help="list every registered world")
    envs.add_argument("--json", action="store_true", help="print a JSON list")
    envs.set_defaults(func=cmd_envs)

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
    tab.add_argument(
        "--config",
        action="append",
        default=[],
        metavar="YAML",
        help="extra YAML preset, merged after the defaults (repeatable)",
    )
    tab.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="config override, e.g. --set tabular.lr=0.05 (repeatable)",
    )
    tab.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    tab.set_defaults(func=cmd_tabular)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (UsageError, ConfigError, ValueError, OSError) as err:
        print(f"dreamer-lvs: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("dreamer-lvs: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
