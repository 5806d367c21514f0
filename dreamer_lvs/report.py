"""The comparison report of a ``compare`` folder: Table IV, CV (Fig. 12), learning curves
(Figs. 10-11), transient traps over training and the discount sweep (Fig. 8).

The maths are pure functions of :class:`RunRecord` lists, read from run folders by
:func:`load_run`; :func:`write_report` writes ``report.json``, ``report.md`` and the PNG
figures into the folder. Final performance is the project's one definition,
:func:`dreamer_lvs.tabular.final_performance` (the mean return of a run's last
``final_window`` greedy evaluation episodes); the mean, std and CV over seeds are
:func:`dreamer_lvs.tabular.aggregate`'s.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import worlds
from dreamer_lvs import tabular
from dreamer_lvs.config import COMPARED, ConfigError, load_config
from dreamer_lvs.io import atomic_write_bytes, atomic_write_json, atomic_write_text
from dreamer_lvs.logger import read_jsonl
from dreamer_lvs.runs import discover_runs, expected_runs, read_results, read_status

PAPER_SOURCE = (
    "Gao et al., Table IV: mean +- std of the return over the last 100 episodes, 10 seeds, "
    "gamma = 1"
)
PAPER_TABLE_IV: dict[str, dict[str, dict[str, tuple[float, float]]]] = {
    # Model-based rows (Dreamer family); compared with the Dreamer runs.
    "dreamer": {
        "cliff": {"dreamer": (0.69, 0.46), "ta": (0.99, 0.09), "lvs": (1.00, 0.00)},
        "gathering": {"dreamer": (2.01, 0.90), "ta": (2.59, 0.81), "lvs": (3.00, 0.03)},
        "doom": {"dreamer": (0.65, 0.48), "ta": (0.83, 0.38), "lvs": (1.00, 0.05)},
        "jaco": {"dreamer": (0.73, 0.45), "ta": (0.81, 0.39), "lvs": (0.99, 0.08)},
        "youbot": {"dreamer": (4.11, 2.02), "ta": (5.00, 0.00), "lvs": (6.00, 0.00)},
    },
    # Model-free rows (vanilla / TA / LVS on Monte Carlo, DMC, A3C, PPO bases); compared
    # with the tabular runs (the Monte Carlo base) on the grid worlds.
    "tabular": {
        "cliff": {"mc": (0.35, 0.46), "ta": (0.89, 0.10), "lvs": (1.00, 0.01)},
        "gathering": {"mc": (1.82, 1.07), "ta": (2.48, 0.34), "lvs": (2.97, 0.29)},
    },
}
STATES = ("done", "failed", "missing")
FIGURES = {
    "cv": "cv.png",
    "curves": "curves.png",
    "traps": "traps.png",
    "gamma": "gamma.png",
}


@dataclass
class RunRecord:
    """What the report needs of one run folder.

    ``state``: ``done`` (results complete), ``failed`` (recorded failed after its retry)
    or ``missing`` (queued, running, interrupted, or no folder yet). ``x`` is the
    environment step (Dreamer) or training episode (tabular) of each greedy evaluation,
    ``curve`` its mean greedy return, ``traps`` its transient-trap flag (None: unknown),
    ``held`` its ``trap_states_held`` (None: not measured, runs before that field).
    """

    name: str
    env: str
    family: str
    method: str
    gamma: float
    seed: int
    state: str = "missing"
    error: str | None = None
    window: int = 100
    x: list[int] = field(default_factory=list)
    curve: list[float] = field(default_factory=list)
    traps: list[bool | None] = field(default_factory=list)
    held: list[int | None] = field(default_factory=list)
    final_trap: bool = False  # the last evaluation's (the final one where there is one)
    final_held: int | None = None
    eval_returns: list[float] = field(default_factory=list)
    train_mean: float = math.nan

    @property
    def key(self) -> tuple[str, str, str, float]:
        return self.env, self.family, self.method, self.gamma

    @property
    def final(self) -> float:
        """Final performance: :func:`tabular.final_performance` over ``window`` episodes."""
        return tabular.final_performance(self.eval_returns, self.window)


# ----------------------------------------------------------------------- reading


def load_run(run_dir: str | Path, name: str) -> RunRecord:
    """Read one run folder made by ``compare`` (``run.json``, ``config.yaml``,
    ``results.json``, ``evals.jsonl``)."""
    run_dir = Path(run_dir)
    status = read_status(run_dir)
    rec = RunRecord(
        name=name,
        env=status["env"],
        family=status.get("family", "dreamer"),
        method=status["method"],
        gamma=float(status["gamma"]),
        seed=int(status["seed"]),
        error=status.get("error"),
    )
    results = read_results(run_dir)
    if results and results.get("completed"):
        rec.state = "done"
    elif status.get("state") == "failed":
        rec.state = "failed"
        return rec
    else:
        return rec
    try:
        cfg = load_config([run_dir / "config.yaml"])
    except ConfigError:
        cfg = None
    evals = read_jsonl(run_dir / "evals.jsonl")
    if rec.family == "tabular":
        rec.window = cfg.tabular.final_window if cfg else rec.window
        rec.x = [int(e["episode"]) for e in evals]
        rec.eval_returns = [float(r) for r in results.get("eval_returns", [])]
        rec.train_mean = float(results.get("train_mean", math.nan))
    else:
        rec.window = cfg.train.final_window if cfg else rec.window
        rec.eval_returns = [float(r) for e in evals for r in e.get("returns", [])]
        train_mean = results.get("train_mean")  # written by train since 0.2.0
        rec.train_mean = math.nan if train_mean is None else float(train_mean)
    if evals:
        rec.final_trap = bool(evals[-1].get("trap"))
        rec.final_held = evals[-1].get("trap_states_held")
    # Curves and trap counts are the periodic evaluations; the final evaluation
    # (train.final_episodes) holds the run's last greedy episodes: its final window.
    evals = [e for e in evals if not e.get("final")]
    if rec.family != "tabular":
        rec.x = [int(e["env_step"]) for e in evals]
    rec.curve = [float(e["mean_return"]) for e in evals]
    rec.traps = [None if e.get("trap") is None else bool(e["trap"]) for e in evals]
    rec.held = [e.get("trap_states_held") for e in evals]
    return rec


def load_runs(out: str | Path) -> list[RunRecord]:
    """Every run folder under ``out``, plus the runs ``compare.json`` lists that have no
    folder yet (``missing``)."""
    out = Path(out)
    records = {}
    for run_dir in discover_runs(out):
        name = run_dir.relative_to(out).as_posix()
        try:
            records[name] = load_run(run_dir, name)
        except (KeyError, TypeError, ValueError):
            continue  # not a run.json written by compare
    for job in expected_runs(out):
        if job["name"] not in records:
            records[job["name"]] = RunRecord(
                name=job["name"],
                env=job["env"],
                family=job.get("family", "dreamer"),
                method=job["method"],
                gamma=float(job["gamma"]),
                seed=int(job["seed"]),
            )
    return sort_records(list(records.values()))


def _order(rec: RunRecord) -> tuple:
    names = [w.short for w in worlds.WORLDS]
    env = names.index(rec.env) if rec.env in names else len(names)
    methods = tabular.METHODS if rec.family == "tabular" else COMPARED
    method = methods.index(rec.method) if rec.method in methods else len(methods)
    return env, rec.env, rec.family, method, rec.method, rec.gamma, rec.seed


def sort_records(records: Sequence[RunRecord]) -> list[RunRecord]:
    """Worlds in registry order, then family, method (paper order), gamma, seed."""
    return sorted(records, key=_order)


def groups(records: Sequence[RunRecord]) -> dict[tuple, list[RunRecord]]:
    """Records by ``(env, family, method, gamma)``, in report order."""
    out: dict[tuple, list[RunRecord]] = defaultdict(list)
    for rec in sort_records(records):
        out[rec.key].append(rec)
    return dict(out)


# -------------------------------------------------------------------------- maths


def paper_numbers(env: str, family: str, method: str, gamma: float) -> tuple[float, float] | None:
    """The paper's ``(mean, std)`` for this row of Table IV (gamma = 1 only), or None."""
    if gamma != 1.0:
        return None
    return PAPER_TABLE_IV.get(family, {}).get(env, {}).get(method)


def seed_result(rec: RunRecord) -> tabular.SeedResult:
    """A finished run as the tabular module's per-seed record (for ``aggregate``)."""
    known = [t for t in rec.traps if t is not None]
    return tabular.SeedResult(
        method=rec.method,
        gamma=rec.gamma,
        seed=rec.seed,
        evals=[{"trap": t} for t in known],
        eval_returns=rec.eval_returns,
        final=rec.final,
        final_trap=rec.final_trap,
        train_mean=rec.train_mean,
    )


def table_row(runs: Sequence[RunRecord]) -> dict[str, Any]:
    """One Table IV row: mean, std (ddof 0) and CV over the finished seeds of one
    ``(env, family, method, gamma)``; failed and missing runs are counted, never averaged."""
    first = runs[0]
    done = [r for r in runs if r.state == "done" and r.eval_returns]
    failed = [r for r in runs if r.state == "failed"]
    counted = {id(r) for r in done + failed}
    missing = [r for r in runs if id(r) not in counted]
    if done:
        row = tabular.aggregate(first.env, [seed_result(r) for r in done])
        for p, r in zip(row["per_seed"], done, strict=True):
            p["final_trap_states_held"] = r.final_held
    else:
        row = {
            "env": first.env,
            "method": first.method,
            "gamma": first.gamma,
            "seeds": 0,
            "final_mean": None,
            "final_std": None,
            "cv": None,
            "per_seed": [],
        }
    paper = paper_numbers(first.env, first.family, first.method, first.gamma)
    row.update(
        family=first.family,
        expected=len(runs),
        failed=len(failed),
        missing=len(missing),
        failed_runs=[{"run": r.name, "error": r.error} for r in failed],
        missing_runs=[r.name for r in missing],
        paper_mean=None if paper is None else paper[0],
        paper_std=None if paper is None else paper[1],
        paper_cv=None if paper is None or paper[0] <= 0 else paper[1] / paper[0],
    )
    return _finite(row)


def table(records: Sequence[RunRecord]) -> list[dict[str, Any]]:
    """Table IV: one row per ``(env, family, method, gamma)``."""
    return [table_row(runs) for runs in groups(records).values()]


def spread(xs: Sequence[Sequence[int]], ys: Sequence[Sequence[float]]) -> dict[str, list]:
    """Mean and std (ddof 0) over runs at each x any run has; ``n``: runs with that x."""
    points: dict[int, list[float]] = defaultdict(list)
    for x, y in zip(xs, ys, strict=True):
        for xi, yi in zip(x, y, strict=True):
            if yi is not None:
                points[int(xi)].append(float(yi))
    grid = sorted(points)
    return {
        "x": grid,
        "mean": [float(np.mean(points[x])) for x in grid],
        "std": [float(np.std(points[x])) for x in grid],
        "n": [len(points[x]) for x in grid],
    }


def curves(records: Sequence[RunRecord]) -> list[dict[str, Any]]:
    """Learning curves: mean greedy return +- std over finished seeds at each evaluation."""
    out = []
    for (env, family, method, gamma), runs in groups(records).items():
        done = [r for r in runs if r.state == "done"]
        if done:
            curve = spread([r.x for r in done], [r.curve for r in done])
            out.append({"env": env, "family": family, "method": method, "gamma": gamma, **curve})
    return out


def trap_counts(records: Sequence[RunRecord]) -> list[dict[str, Any]]:
    """Seeds whose greedy policy holds a transient trap at each evaluation (``trapped``)
    out of the seeds where that is known (``seeds``)."""
    out = []
    for (env, family, method, gamma), runs in groups(records).items():
        points: dict[int, list[bool]] = defaultdict(list)
        for r in runs:
            if r.state != "done":
                continue
            for x, t in zip(r.x, r.traps, strict=True):
                if t is not None:
                    points[x].append(t)
        if points:
            grid = sorted(points)
            out.append(
                {
                    "env": env,
                    "family": family,
                    "method": method,
                    "gamma": gamma,
                    "x": grid,
                    "trapped": [int(sum(points[x])) for x in grid],
                    "seeds": [len(points[x]) for x in grid],
                }
            )
    return out


def gamma_sweep(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Fig. 8: per ``(env, family, method)`` with several gammas, final mean +- std and CV
    against gamma (empty when no method has more than one gamma)."""
    by: dict[tuple, list[dict]] = defaultdict(list)
    for row in rows:
        by[row["env"], row["family"], row["method"]].append(row)
    out = []
    for (env, family, method), group in by.items():
        if len(group) < 2:
            continue
        group = sorted(group, key=lambda r: r["gamma"])
        out.append(
            {
                "env": env,
                "family": family,
                "method": method,
                "gamma": [r["gamma"] for r in group],
                "final_mean": [r["final_mean"] for r in group],
                "final_std": [r["final_std"] for r in group],
                "cv": [r["cv"] for r in group],
                "seeds": [r["seeds"] for r in group],
            }
        )
    return out


def _finite(obj: Any) -> Any:
    """JSON-safe: non-finite floats become None, recursively."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    return obj


def build_report(out: str | Path) -> dict[str, Any]:
    """The whole report of a compare folder as one JSON-ready dict.

    Raises:
        ValueError: ``out`` is not a folder or holds no run.
    """
    out = Path(out)
    if not out.is_dir():
        raise ValueError(f"'{out}' is not a folder")
    records = load_runs(out)
    if not records:
        raise ValueError(f"no compare runs under '{out}' (expected {{world}}/{{method}}/...)")
    rows = table(records)
    windows = sorted({r.window for r in records if r.state == "done"})
    try:
        calls = json.loads((out / "compare.json").read_text(encoding="utf-8")).get("calls", [])
    except (OSError, ValueError):
        calls = []
    return _finite(
        {
            "dir": str(out),
            "definition": (
                "final performance = mean return of the last "
                f"{'/'.join(map(str, windows)) or 100} greedy evaluation episodes of a run; "
                "mean +- std (population, ddof 0) over finished seeds; cv = std / mean"
            ),
            "paper": PAPER_SOURCE,
            "table": rows,
            "runs": {s: sum(r.state == s for r in records) for s in STATES},
            "curves": curves(records),
            "traps": trap_counts(records),
            "gamma_sweep": gamma_sweep(rows),
            "calls": calls,
        }
    )


# --------------------------------------------------------------------- rendering


def _num(value: float | None, digits: int = 3) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def _label(row: dict[str, Any]) -> str:
    return f"tabular {row['method']}" if row["family"] == "tabular" else row["method"]


def markdown_table(report: dict[str, Any]) -> list[str]:
    """The Table IV rows of ``report`` as markdown lines."""
    lines = [
        "| world | method | gamma | seeds | final (mean +- std) | CV | failed | missing "
        "| paper (Table IV) | paper CV |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in report["table"]:
        final = (
            "-"
            if row["final_mean"] is None
            else f"{row['final_mean']:.3f} +- {row['final_std']:.3f}"
        )
        paper = (
            "-"
            if row["paper_mean"] is None
            else f"{row['paper_mean']:.2f} +- {row['paper_std']:.2f}"
        )
        lines.append(
            f"| {row['env']} | {_label(row)} | {row['gamma']:g} | {row['seeds']}/"
            f"{row['expected']} | {final} | {_num(row['cv'])} | {row['failed']} | "
            f"{row['missing']} | {paper} | {_num(row['paper_cv'], 2)} |"
        )
    return lines


def render_markdown(report: dict[str, Any]) -> str:
    """``report.md``: the table, failed runs, per-seed finals, figures, the sweep."""
    lines = [f"# Comparison: {report['dir']}", ""]
    lines += [f"{report['definition'].capitalize()}.", f"Paper: {report['paper']}.", ""]
    lines += markdown_table(report)
    runs = report["runs"]
    lines += ["", f"Runs: {runs['done']} done, {runs['failed']} failed, {runs['missing']} missing."]
    for call in report.get("calls", [])[-1:]:
        lines.append(
            f"Last compare call: {call['runs']} runs ({call['skipped']} already finished), "
            f"backend {call['backend']}, wall time {call['wall_s']:.0f} s."
        )
    failed = [f for row in report["table"] for f in row["failed_runs"]]
    if failed:
        lines += ["", "## Failed runs (retried once)", ""]
        lines += [f"- `{f['run']}`: {f['error']}" for f in failed]
    lines += [
        "",
        "## Per seed",
        "",
        "Final performance per seed; `*`: the final greedy policy holds a transient trap"
        " (one action per state); `*(hN)`: N of its states held by the history-aware check"
        " (`trap_states_held`), where the run measured it.",
        "",
        "```",
    ]
    for row in report["table"]:
        seeds = " ".join(
            f"{p['seed']}:{_num(p['final'], 2)}{_trap_mark(p)}" for p in row["per_seed"]
        )
        lines.append(f"{row['env']:<10} {_label(row):<12} gamma {row['gamma']:<6g}: {seeds}")
    lines += ["```", "", "## Figures", ""]
    lines += [
        f"![coefficient of variation per method (Fig. 12)]({FIGURES['cv']})",
        "",
        f"![learning curves, mean +- std over seeds (Figs. 10-11)]({FIGURES['curves']})",
        "",
        f"![seeds with a transient trap at each evaluation]({FIGURES['traps']})",
    ]
    if report["gamma_sweep"]:
        lines += ["", "## Discount sweep (Fig. 8)", "", f"![final vs gamma]({FIGURES['gamma']})"]
        lines += [
            "",
            "| world | method | gamma | final (mean +- std) | CV |",
            "|---|---|---|---|---|",
        ]
        for s in report["gamma_sweep"]:
            for g, m, sd, cv in zip(
                s["gamma"], s["final_mean"], s["final_std"], s["cv"], strict=True
            ):
                final = "-" if m is None else f"{m:.3f} +- {sd:.3f}"
                lines.append(f"| {s['env']} | {_label(s)} | {g:g} | {final} | {_num(cv)} |")
    return "\n".join(lines) + "\n"


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> None:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    atomic_write_bytes(path, buffer.getvalue())


def _panels(items: Sequence[dict[str, Any]]) -> dict[tuple[str, str], list[dict[str, Any]]]:
    """Items by ``(env, family)``: one figure panel each."""
    out: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for item in items:
        out[item["env"], item["family"]].append(item)
    return dict(out)


def main_gamma(items: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The items at each panel's main gamma (1.0 where present, else the largest): the
    CV chart, curves and trap counts show that one; the sweep shows every gamma."""
    gammas: dict[tuple, set[float]] = defaultdict(set)
    for item in items:
        gammas[item["env"], item["family"]].add(item["gamma"])
    main = {k: 1.0 if 1.0 in v else max(v) for k, v in gammas.items()}
    return [i for i in items if i["gamma"] == main[i["env"], i["family"]]]


def _title(env: str, family: str, gamma: float) -> str:
    return f"{env}{' (tabular)' if family == 'tabular' else ''}, gamma = {gamma:g}"


def _figure(plt, n: int):
    fig, axes = plt.subplots(1, max(n, 1), figsize=(5.2 * max(n, 1), 3.6), dpi=100, squeeze=False)
    return fig, axes[0]


def plot_cv(report: dict[str, Any], path: Path) -> None:
    """Fig. 12: CV per method, one panel per world (at its largest gamma); the paper's CV
    (std / mean of its Table IV) hatched beside ours."""
    plt = _pyplot()
    panels = _panels(main_gamma(report["table"]))
    fig, axes = _figure(plt, len(panels))
    for ax, ((env, family), items) in zip(axes, panels.items(), strict=False):
        xs = np.arange(len(items))
        ours = [np.nan if r["cv"] is None else r["cv"] for r in items]
        paper = [np.nan if r["paper_cv"] is None else r["paper_cv"] for r in items]
        ax.bar(xs - 0.2, ours, 0.4, label="ours")
        if not all(np.isnan(paper)):
            ax.bar(xs + 0.2, paper, 0.4, hatch="//", fill=False, label="paper (Table IV)")
        ax.set_xticks(xs, [r["method"] for r in items])
        ax.set_title(_title(env, family, items[0]["gamma"]))
        ax.set_ylabel("CV = std / mean of final performance")
        ax.grid(axis="y", alpha=0.3)
        ax.legend()
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)


def plot_curves(report: dict[str, Any], path: Path) -> None:
    """Figs. 10-11: mean greedy return with a shaded +- std band per method, one panel per
    world; the paper's final mean as a dotted line of the same colour."""
    plt = _pyplot()
    panels = _panels(main_gamma(report["curves"]))
    fig, axes = _figure(plt, len(panels))
    for ax, ((env, family), items) in zip(axes, panels.items(), strict=False):
        for c in items:
            x, m, s = np.array(c["x"]), np.array(c["mean"]), np.array(c["std"])
            (line,) = ax.plot(x, m, label=c["method"])
            ax.fill_between(x, m - s, m + s, color=line.get_color(), alpha=0.2)
            paper = paper_numbers(env, family, c["method"], c["gamma"])
            if paper is not None:
                ax.axhline(paper[0], color=line.get_color(), ls=":", lw=1)
        ax.set_xlabel("training episodes" if family == "tabular" else "environment steps")
        ax.set_ylabel("greedy return")
        ax.set_title(_title(env, family, items[0]["gamma"]) + "  (dotted: paper)")
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)


def _trap_mark(seed: dict[str, Any]) -> str:
    """``*`` for a final transient trap, with ``(h N)`` where its held count is known."""
    if not seed["final_trap"]:
        return ""
    held = seed.get("final_trap_states_held")
    return "*" if held is None else f"*(h{held})"


def plot_traps(report: dict[str, Any], path: Path) -> None:
    """Seeds whose greedy policy holds a transient trap at each evaluation, per method."""
    plt = _pyplot()
    panels = _panels(main_gamma(report["traps"]))
    fig, axes = _figure(plt, len(panels))
    for ax, ((env, family), items) in zip(axes, panels.items(), strict=False):
        for c in items:
            ax.step(c["x"], c["trapped"], where="mid", label=c["method"])
        ax.yaxis.get_major_locator().set_params(integer=True)
        ax.set_xlabel("training episodes" if family == "tabular" else "environment steps")
        ax.set_ylabel("seeds with a transient trap")
        ax.set_title(_title(env, family, items[0]["gamma"]))
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)


def plot_gamma(report: dict[str, Any], path: Path) -> None:
    """Fig. 8: final performance (mean +- std over seeds) against gamma, per method."""
    plt = _pyplot()
    panels = _panels(report["gamma_sweep"])
    fig, axes = _figure(plt, len(panels))
    for ax, ((env, family), items) in zip(axes, panels.items(), strict=False):
        for s in items:
            m = [np.nan if v is None else v for v in s["final_mean"]]
            sd = [np.nan if v is None else v for v in s["final_std"]]
            ax.errorbar(s["gamma"], m, yerr=sd, marker="o", capsize=3, label=s["method"])
        ax.set_xlabel("gamma")
        ax.set_ylabel("final performance")
        ax.set_title(f"{env}{' (tabular)' if family == 'tabular' else ''}")
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)


EVAL_COLUMNS = (
    "env", "method", "gamma", "seed", "env_step", "episode", "final", "mean_return",
    "success_rate", "trap_states", "trap_states_held", "cycle_rate", "revisit_precision",
    "revisit_recall",
)  # fmt: skip


def evals_csv(out: str | Path) -> str:
    """``evals.csv``: one row per greedy evaluation of every run folder under ``out``
    (``env_step`` for Dreamer-family runs, the training ``episode`` for tabular seeds);
    empty cells where a run does not measure a column: a comparison's curves and trap
    counts without its run folders."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, EVAL_COLUMNS, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    for run_dir in discover_runs(out):
        try:
            status = read_status(run_dir)
            who = {k: status[k] for k in ("env", "method", "gamma", "seed")}
        except (KeyError, TypeError, ValueError):
            continue
        for e in read_jsonl(run_dir / "evals.jsonl"):
            writer.writerow({"final": False, **e, **who})  # rows without the key: periodic
    return buffer.getvalue()


def write_report(out: str | Path) -> Path:
    """Write ``report.json``, ``report.md``, ``evals.csv`` and the figures into ``out``;
    returns the path of ``report.md``."""
    out = Path(out)
    report = build_report(out)
    atomic_write_text(out / "evals.csv", evals_csv(out))
    plot_cv(report, out / FIGURES["cv"])
    plot_curves(report, out / FIGURES["curves"])
    plot_traps(report, out / FIGURES["traps"])
    if report["gamma_sweep"]:
        plot_gamma(report, out / FIGURES["gamma"])
    atomic_write_json(out / "report.json", report)
    atomic_write_text(out / "report.md", render_markdown(report))
    return out / "report.md"
