"""Typed configuration: dataclass schema, YAML presets, dotted overrides.

The resolved configuration of a run is built in three layers, later ones winning:

1. the dataclass defaults of the schema below;
2. YAML presets, deep-merged in the order given (each may set any subset of keys);
3. command-line overrides ``a.b=value``, applied in order.

Every field carries its help text in ``field(metadata={"help": ...})``; :func:`describe`
lists them for the command line. Unknown keys and ill-typed values raise
:class:`ConfigError` with one line of text naming the key (and the nearest valid key).
The result is a frozen dataclass; :func:`save_config` writes it to the run folder.

The machinery is generic: a field whose type is a dataclass is a section (nested
mapping); leaf types may be ``bool``, ``int``, ``float``, ``str``, ``Literal[...]``,
``X | None``, ``tuple[T, ...]``, ``tuple[A, B]`` and ``list[T]`` (prefer tuples: lists
keep a frozen config mutable).

Presets live in ``configs/`` at the repository root (:data:`CONFIG_DIR`). They are not
part of the installed package, so they are found only in a source checkout (the
project is installed with ``pip install -e .``); without them the dataclass defaults
still apply, since ``configs/defaults.yaml`` is generated from them (:func:`defaults_yaml`).
"""

from __future__ import annotations

import dataclasses
import difflib
import re
import types
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any, Literal, Union, get_args, get_origin, get_type_hints

import yaml

import worlds
from dreamer_lvs.io import atomic_write_text

CONFIG_DIR = Path(__file__).resolve().parent.parent / "configs"
"""Folder of YAML presets: ``defaults.yaml`` and ``{kind}/{name}.yaml``."""


def _opt(default: Any, doc: str) -> Any:
    """A leaf field with a default value and its help text."""
    return field(default=default, metadata={"help": doc})


def _section(cls: type, doc: str) -> Any:
    """A nested section (a dataclass field built by its own defaults) with help text."""
    return field(default_factory=cls, metadata={"help": doc})


# --------------------------------------------------------------------------- schema


WORLD_OPTIONS: dict[str, tuple[str, ...]] = {
    "camera": ("overhead", "onboard"),
    "control": ("continuous", "lattice"),
}
"""World-specific ``env`` keys and their values; ``envs.make_env`` passes a key that is
set to the worlds whose constructor takes it."""


@dataclass(frozen=True)
class EnvConfig:
    """The environment."""

    name: str = _opt("cliff", "World short name (e.g. cliff, gathering) or Gymnasium id.")
    obs: str = _opt("vector", 'Observation kind: "vector" or "pixels".')
    image_size: int = _opt(64, "Side length in pixels of pixel observations.")
    layout: str | None = _opt(
        None, "ASCII map text, or a path to a file holding one; null = the world's default."
    )
    slip_prob: float = _opt(0.4, "Probability of a random move inside slip cells.")
    horizon: int | None = _opt(None, "Episode step limit; null = the world's registered default.")
    camera: str | None = _opt(
        None,
        "youBot's camera: overhead (the whole room from above) or onboard (the robot's own "
        "forward view, the paper's); null = the world's default (overhead).",
    )
    control: str | None = _opt(
        None,
        "Jaco's arm control: continuous (each action displaces the grip target, reached "
        "through the joints with contacts, the paper's) or lattice (the hand placed on "
        "0.1 m cells by inverse kinematics); null = the world's default (continuous).",
    )

    def __post_init__(self):
        _require(
            self.obs in ("vector", "pixels"), "env.obs", "must be 'vector' or 'pixels'", self.obs
        )
        for key, choices in WORLD_OPTIONS.items():
            value = getattr(self, key)
            _require(
                value is None or value in choices,
                f"env.{key}",
                f"must be one of {', '.join(choices)} or null",
                value,
            )
        _require(self.image_size >= 8, "env.image_size", "must be >= 8", self.image_size)
        _require(
            0.0 <= self.slip_prob <= 1.0, "env.slip_prob", "must lie in [0, 1]", self.slip_prob
        )
        _require(
            self.horizon is None or self.horizon > 0,
            "env.horizon",
            "must be positive",
            self.horizon,
        )


@dataclass(frozen=True)
class TabularConfig:
    """The tabular Monte Carlo agent."""

    lr: float = _opt(0.05, "Constant step size of the Monte Carlo update.")
    epsilon: float = _opt(0.3, "Probability of a uniformly random action.")
    episodes: int = _opt(3000, "Training episodes per seed.")
    eval_every: int = _opt(50, "Training episodes between greedy evaluations.")
    eval_episodes: int = _opt(10, "Greedy episodes per evaluation.")
    final_window: int = _opt(
        100, "Final performance = mean return of the last N greedy evaluation episodes."
    )

    def __post_init__(self):
        _require(self.lr > 0, "tabular.lr", "must be positive", self.lr)
        _require(0.0 <= self.epsilon <= 1.0, "tabular.epsilon", "must lie in [0, 1]", self.epsilon)
        for key in ("episodes", "eval_every", "eval_episodes", "final_window"):
            value = getattr(self, key)
            _require(value > 0, f"tabular.{key}", "must be positive", value)


@dataclass(frozen=True)
class ModelConfig:
    """The world model (DreamerV3 names; the size presets in configs/size/ set the widths)."""

    deter: int = _opt(256, "RSSM deterministic (GRU) state size.")
    hidden: int = _opt(256, "Width of the RSSM input and output blocks.")
    stoch: int = _opt(16, "Number of categorical latent groups.")
    classes: int = _opt(16, "Classes per latent group.")
    units: int = _opt(256, "Width of MLP layers (encoder, decoder, heads, actor, critic).")
    mlp_layers: int = _opt(1, "Hidden layers of every MLP and head.")
    cnn_depth: int = _opt(16, "Channels of the first CNN stage (doubling per stage).")
    bins: int = _opt(255, "Two-hot bins of the reward head and critic (symlog -20..20).")
    unimix: float = _opt(0.01, "Uniform mixture of latent and discrete action distributions.")
    free_nats: float = _opt(1.0, "Free bits applied to the dynamics and representation KL.")
    dyn_scale: float = _opt(0.5, "Weight of the dynamics KL loss.")
    rep_scale: float = _opt(0.1, "Weight of the representation KL loss.")
    prior_heads: float = _opt(
        0.0,
        "Weight of the reward and continue losses on prior features, the states imagination "
        "sees; 0 = DreamerV3's (posterior features only).",
    )
    lr: float = _opt(1e-4, "World-model Adam learning rate.")
    eps: float = _opt(1e-8, "World-model Adam epsilon.")
    clip: float = _opt(1000.0, "World-model gradient norm clip.")

    def __post_init__(self):
        for key in ("deter", "hidden", "stoch", "classes", "units", "cnn_depth", "bins"):
            _require(getattr(self, key) > 0, f"model.{key}", "must be positive", getattr(self, key))
        _require(self.mlp_layers >= 0, "model.mlp_layers", "must be >= 0", self.mlp_layers)
        _require(0 <= self.unimix < 1, "model.unimix", "must lie in [0, 1)", self.unimix)
        for key in ("lr", "eps", "clip"):
            _require(getattr(self, key) > 0, f"model.{key}", "must be positive", getattr(self, key))


@dataclass(frozen=True)
class BehaviorConfig:
    """Actor-critic learning in imagination."""

    horizon: int = _opt(15, "Imagination horizon H.")
    discount: float = _opt(1.0, "Discount gamma (1.0: the paper's undiscounted objective).")
    lam: float = _opt(0.95, "Lambda of the lambda-returns.")
    entropy: float = _opt(3e-4, "Actor entropy bonus.")
    slowreg: float = _opt(1.0, "Weight of the slow-critic regulariser.")
    slow_fraction: float = _opt(0.02, "EMA fraction of the slow critic per update.")
    retnorm_decay: float = _opt(0.99, "EMA decay of the return percentiles.")
    cont_mode: bool = _opt(
        False,
        "Imagine with the mode of the continue head (DreamerV3) instead of its probability.",
    )
    actor_lr: float = _opt(3e-5, "Actor Adam learning rate.")
    critic_lr: float = _opt(3e-5, "Critic Adam learning rate.")
    eps: float = _opt(1e-5, "Actor and critic Adam epsilon.")
    clip: float = _opt(100.0, "Actor and critic gradient norm clip.")

    def __post_init__(self):
        _require(self.horizon > 0, "behavior.horizon", "must be positive", self.horizon)
        _require(0 < self.discount <= 1, "behavior.discount", "must lie in (0, 1]", self.discount)
        _require(0 <= self.lam <= 1, "behavior.lam", "must lie in [0, 1]", self.lam)
        _require(
            0 < self.slow_fraction <= 1,
            "behavior.slow_fraction",
            "must lie in (0, 1]",
            self.slow_fraction,
        )
        for key in ("actor_lr", "critic_lr", "eps", "clip"):
            _require(
                getattr(self, key) > 0, f"behavior.{key}", "must be positive", getattr(self, key)
            )


@dataclass(frozen=True)
class LVSConfig:
    """Last-visit sampling in imagination (``train.method=lvs``)."""

    revisit: str = _opt(
        "code",
        "Same-state test: code (latent argmax codes), distance (latent total variation), "
        "embed (cosine distance of the encoder's embeddings of the observations; needs "
        "lvs.source=replay), oracle (the world's info['revisit_key']; needs "
        "lvs.source=replay) or off (no revisits: a plain Q critic).",
    )
    source: str = _opt(
        "replay",
        "Where the critic's targets come from: replay (replayed real windows, the paper's "
        "Algorithm 1 with bootstraps at window ends) or imagination (imagined windows).",
    )
    threshold: float = _opt(
        0.0,
        "code: largest fraction of differing latent groups; distance: largest mean "
        "total-variation distance; embed: largest cosine distance; still the same state.",
    )
    horizon: int = _opt(
        10, "Imagination horizon of LVS (the paper's model-based agent: 10); 0 = behavior.horizon."
    )
    starts: int = _opt(
        512,
        "Imagination start states per update, drawn from the B * T posterior states "
        "(0 = all); 512 of 1024 keeps an LVS update's cost close to Dreamer's.",
    )
    bootstrap_revisit: bool = _opt(
        True, "Count the bootstrap state s_H in revisit detection (a return to s_t at s_H)."
    )
    lv_margin: int = _opt(
        0, "Do not train Q_lv from last visits in the final N steps of a window (0: train all)."
    )
    lv_prior: float = _opt(
        0.1,
        "Weight of a pull of Q_lv towards 0 at revisit samples: a prior for actions that "
        "are never a last visit (e.g. into a wall); 0 = the paper's masked estimator.",
    )
    prior_at: str = _opt(
        "revisit",
        "Where lvs.lv_prior pulls Q_lv to 0: revisit (every revisit sample) or self_loop "
        "(only where s_{t+1} is s_t, e.g. a wall bump: the one action that can never be a "
        "last visit, leaving the other revisit samples unbiased).",
    )
    act: str = _opt(
        "q",
        "Acting policy: q (greedy on Q_rv + Q_lv, as the paper's Q-based agents act; no "
        "actor is trained) or actor (Dreamer's actor, trained on Q in imagination); "
        "lvs.explore is mixed into either.",
    )
    tie: float = _opt(
        0.0,
        "With lvs.act=q, actions whose Q_rv + Q_lv lies within this of the largest share "
        "the greedy probability of the behaviour policy (the tabular agents break exact "
        "ties at random; a network's values where it has learned nothing differ by noise, "
        "and their argmax walks one fixed loop); 0 = argmax. Evaluation stays argmax.",
    )
    explore: float = _opt(
        0.3,
        "Probability of a uniformly random action in the behaviour policy, in imagination and "
        "when acting in training (the paper's exploration rate); 0 = the acting policy alone.",
    )
    explore_final: float = _opt(
        0.3,
        "Exploration rate reached at env step lvs.explore_steps, linearly from lvs.explore "
        "(and kept after it); with lvs.explore_steps 0 the rate stays lvs.explore.",
    )
    explore_steps: int = _opt(
        0, "Env steps of the linear decay from lvs.explore to lvs.explore_final (0: none)."
    )

    def __post_init__(self):
        _require(
            self.revisit in ("code", "distance", "embed", "oracle", "off"),
            "lvs.revisit",
            "must be code, distance, embed, oracle or off",
            self.revisit,
        )
        _require(self.lv_prior >= 0, "lvs.lv_prior", "must be >= 0", self.lv_prior)
        _require(
            self.prior_at in ("revisit", "self_loop"),
            "lvs.prior_at",
            "must be revisit or self_loop",
            self.prior_at,
        )
        _require(self.act in ("actor", "q"), "lvs.act", "must be actor or q", self.act)
        _require(self.tie >= 0, "lvs.tie", "must be >= 0", self.tie)
        _require(0 <= self.explore <= 1, "lvs.explore", "must lie in [0, 1]", self.explore)
        _require(
            0 <= self.explore_final <= 1,
            "lvs.explore_final",
            "must lie in [0, 1]",
            self.explore_final,
        )
        _require(self.explore_steps >= 0, "lvs.explore_steps", "must be >= 0", self.explore_steps)
        _require(
            self.source in ("imagination", "replay"),
            "lvs.source",
            "must be imagination or replay",
            self.source,
        )
        _require(
            self.revisit not in ("embed", "oracle") or self.source == "replay",
            "lvs.revisit",
            f"{self.revisit} needs real observations, which imagined steps lack: set "
            "lvs.source=replay",
            self.revisit,
        )
        _require(0 <= self.threshold <= 1, "lvs.threshold", "must lie in [0, 1]", self.threshold)
        for key in ("horizon", "starts", "lv_margin"):
            _require(getattr(self, key) >= 0, f"lvs.{key}", "must be >= 0", getattr(self, key))


LVS_KEYS_READ_BY_ALL = ("revisit", "threshold")
"""``lvs`` keys every method reads: the evaluation's latent detector (precision, recall)."""


def unread_keys(method: str) -> frozenset[str]:
    """Dotted config keys a run of ``method`` never reads: the ``lvs`` keys other than
    :data:`LVS_KEYS_READ_BY_ALL` for ``dreamer`` and ``ta``; none for ``lvs``. Changing
    one of them changes nothing about such a run, so resuming it or skipping it as
    finished stays valid."""
    if method == "lvs":
        return frozenset()
    keys = (f.name for f in dataclasses.fields(LVSConfig))
    return frozenset(f"lvs.{k}" for k in keys if k not in LVS_KEYS_READ_BY_ALL)


@dataclass(frozen=True)
class TrainConfig:
    """The training loop."""

    method: str = _opt(
        "dreamer",
        "Method: dreamer (vanilla), ta (time-awareness: elapsed time observed, timeouts "
        "terminal) or lvs (last-visit sampling).",
    )
    size: str = _opt(
        "world",
        "Size preset applied (configs/size/*.yaml), for the record; world = the world "
        "preset's own dimensions.",
    )
    steps: int = _opt(40000, "Environment steps to train for.")
    prefill: int = _opt(1000, "Uniformly random environment steps before training starts.")
    prefill_hold: float = _opt(
        1.0,
        "Mean number of steps a random prefill action is held (geometric, drawn anew at "
        "every episode start): 1 = a new uniform action every step, DreamerV3's prefill.",
    )
    batch: int = _opt(16, "Sequences per batch B.")
    length: int = _opt(64, "Sequence length T.")
    train_ratio: float = _opt(
        512.0, "Replayed steps per environment step; updates per step = ratio / (B * T)."
    )
    capacity: int = _opt(1_000_000, "Replay capacity in steps.")
    recent: float = _opt(
        0.0,
        "Fraction of each batch drawn from the newest train.recent_steps steps (the rest "
        "uniformly from the replay); 0 = uniform replay, DreamerV3's 2023 default.",
    )
    recent_steps: int = _opt(2000, "Size in env steps of the recent window of train.recent.")
    chunk: int = _opt(1024, "Steps per replay chunk file.")
    log_every: int = _opt(500, "Environment steps between metric records.")
    eval_every: int = _opt(2000, "Environment steps between greedy evaluations.")
    eval_episodes: int = _opt(10, "Greedy episodes per evaluation.")
    final_window: int = _opt(
        100, "Final performance = mean return of the last N greedy evaluation episodes."
    )
    final_episodes: int = _opt(
        100,
        "Greedy episodes of the final evaluation, run once training reaches train.steps "
        "(0 = none): the last greedy episodes, so final performance is the final policy's.",
    )
    solve_at: float | None = _opt(
        None,
        "Stop once solved: when a greedy evaluation's mean return reaches this, a "
        "train.confirm_episodes greedy evaluation on episodes of its own confirms it, and "
        "training stops at the first confirmation; null = train all train.steps.",
    )
    confirm_episodes: int = _opt(100, "Greedy episodes of a confirmation (train.solve_at).")
    checkpoint_every: int = _opt(500, "Updates between checkpoints (and one at exit).")
    device: str = _opt("auto", "auto (CUDA when present), cpu, cuda or cuda:N.")
    precision: str = _opt("auto", "auto (bf16 on CUDA, fp32 on CPU), fp32 or bf16 (autocast).")
    threads: int = _opt(0, "torch CPU threads; 0 = all cores.")
    compile: bool = _opt(False, "torch.compile the world model and behaviour networks.")

    def __post_init__(self):
        _require(self.method in METHODS, "train.method", f"must be one of {METHODS}", self.method)
        for key in (
            "steps",
            "batch",
            "length",
            "capacity",
            "chunk",
            "log_every",
            "eval_every",
            "final_window",
            "checkpoint_every",
            "confirm_episodes",
        ):
            _require(getattr(self, key) > 0, f"train.{key}", "must be positive", getattr(self, key))
        _require(0 <= self.recent <= 1, "train.recent", "must lie in [0, 1]", self.recent)
        for key in ("prefill", "eval_episodes", "final_episodes", "threads", "recent_steps"):
            _require(getattr(self, key) >= 0, f"train.{key}", "must be >= 0", getattr(self, key))
        _require(self.train_ratio > 0, "train.train_ratio", "must be positive", self.train_ratio)
        _require(self.prefill_hold >= 1, "train.prefill_hold", "must be >= 1", self.prefill_hold)
        _require(
            self.precision in ("auto", "fp32", "bf16"),
            "train.precision",
            "must be auto, fp32 or bf16",
            self.precision,
        )
        _require(
            re.fullmatch(r"auto|cpu|cuda(:\d+)?", self.device) is not None,
            "train.device",
            "must be auto, cpu, cuda or cuda:N",
            self.device,
        )

    def final_evaluation_due(self, env_steps: int, solved: bool, evaluated: bool) -> bool:
        """A run at ``env_steps`` owes its ``final_episodes`` evaluation: it reached
        ``steps``, was not stopped solved (``solve_at``), and has none at this step
        (``evaluated``). Read by the trainer (its counters) and by ``compare`` (a run's
        ``results.json``), so a finished run without one resumes to run it."""
        return (
            self.final_episodes > 0
            and env_steps >= self.steps
            and not evaluated
            and not (solved and self.solve_at is not None)
        )


@dataclass(frozen=True)
class RecordConfig:
    """Rerun recordings of greedy evaluations (``dreamer_lvs/recording.py``)."""

    every: int = _opt(
        1, "Record every N-th evaluation into RUN_DIR/recordings/ (0 = off; 1 = every one)."
    )
    episodes: int = _opt(1, "Greedy evaluation episodes per recording (the first N).")
    jpeg_quality: int = _opt(85, "JPEG quality of the recorded frames; 0 = lossless PNG.")

    def __post_init__(self):
        _require(self.every >= 0, "record.every", "must be >= 0", self.every)
        _require(self.episodes > 0, "record.episodes", "must be positive", self.episodes)
        _require(
            0 <= self.jpeg_quality <= 100,
            "record.jpeg_quality",
            "must lie in [0, 100]",
            self.jpeg_quality,
        )


METHODS = ("dreamer", "ta", "lvs")
"""Dreamer-family methods of ``train.method``."""

VARIANTS = {"lvs-off": ("lvs", ("lvs.revisit=off",))}
"""Comparison arms that are a method with overrides: ``lvs-off`` is LVS with every step a
last visit (a plain Q critic), the control that isolates the return split."""

COMPARED = (*METHODS, *VARIANTS)
"""The arms of ``compare`` and ``report``, in table order."""


def method_overrides(arm: str) -> tuple[str, list[str]]:
    """``(train.method, overrides)`` of a comparison arm (a method or a variant)."""
    if arm in VARIANTS:
        method, sets = VARIANTS[arm]
        return method, list(sets)
    return arm, []


@dataclass(frozen=True)
class Config:
    """A whole run."""

    seed: int = _opt(0, "Base random seed (tabular: the first seed of the range).")
    logdir: str = _opt("logs", "Folder under which run folders are created.")
    env: EnvConfig = _section(EnvConfig, "The environment.")
    tabular: TabularConfig = _section(TabularConfig, "The tabular Monte Carlo agent.")
    model: ModelConfig = _section(ModelConfig, "The world model.")
    behavior: BehaviorConfig = _section(BehaviorConfig, "Actor-critic learning in imagination.")
    lvs: LVSConfig = _section(LVSConfig, "Last-visit sampling in imagination.")
    train: TrainConfig = _section(TrainConfig, "The Dreamer training loop.")
    record: RecordConfig = _section(RecordConfig, "Rerun recordings of evaluations.")

    def __post_init__(self):
        _require(self.seed >= 0, "seed", "must be non-negative", self.seed)


# ---------------------------------------------------------------------- machinery


class ConfigError(ValueError):
    """A configuration problem, described in one line of text."""


def _require(condition: bool, key: str, rule: str, value: Any) -> None:
    """Raise :class:`ConfigError` naming ``key`` unless ``condition`` holds."""
    if not condition:
        raise ConfigError(f"config key '{key}' {rule}, got {value!r}")


class _Mismatch(Exception):
    """Internal: a value does not fit a type."""


_SCIENTIFIC = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+")
_NULLS = frozenset({"null", "Null", "NULL", "~", "None"})


@cache
def _hints(cls: type) -> dict[str, Any]:
    """Resolved field types of a dataclass, in declaration order."""
    hints = get_type_hints(cls)
    return {f.name: hints[f.name] for f in dataclasses.fields(cls)}


def _is_section(tp: Any) -> bool:
    return isinstance(tp, type) and dataclasses.is_dataclass(tp)


def _type_name(tp: Any) -> str:
    if isinstance(tp, type) and get_origin(tp) is None:
        return tp.__name__
    return str(tp).replace("typing.", "")


def _all_keys(cls: type, prefix: str = "") -> list[str]:
    """Every dotted key of a schema: sections and leaves."""
    keys = []
    for name, tp in _hints(cls).items():
        keys.append(prefix + name)
        if _is_section(tp):
            keys.extend(_all_keys(tp, f"{prefix}{name}."))
    return keys


def _unknown(key: str, schema: type) -> ConfigError:
    keys = _all_keys(schema)
    near = difflib.get_close_matches(key, keys, n=1)
    if not near:  # e.g. 'lr' -> 'tabular.lr': match on the last part alone
        leaves = {k.rsplit(".", 1)[-1]: k for k in reversed(keys)}
        near = [leaves[m] for m in difflib.get_close_matches(key.rsplit(".", 1)[-1], leaves, 1)]
    hint = f" (did you mean '{near[0]}'?)" if near else ""
    return ConfigError(f"unknown config key '{key}'{hint}")


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _coerce(value: Any, tp: Any) -> Any:
    """Check ``value`` against ``tp`` and convert it; raise _Mismatch if it does not fit."""
    origin, args = get_origin(tp), get_args(tp)
    if origin in (Union, types.UnionType):
        if type(None) in args and (value is None or (isinstance(value, str) and value in _NULLS)):
            return None
        for arg in args:
            if arg is not type(None):
                try:
                    return _coerce(value, arg)
                except _Mismatch:
                    pass
        raise _Mismatch
    if origin is Literal:
        if value in args:
            return value
        raise _Mismatch
    if origin in (tuple, list):
        if not isinstance(value, list | tuple):
            raise _Mismatch
        if origin is tuple and not (len(args) == 2 and args[1] is Ellipsis):
            if len(value) != len(args):
                raise _Mismatch
            return tuple(_coerce(v, a) for v, a in zip(value, args, strict=True))
        return origin(_coerce(v, args[0]) for v in value) if args else origin(value)
    return _coerce_scalar(value, tp)


def _coerce_scalar(value: Any, tp: Any) -> Any:
    if tp is bool and isinstance(value, bool):
        return value
    if tp is int and isinstance(value, int) and not isinstance(value, bool):
        return value
    if tp is float and isinstance(value, int | float) and not isinstance(value, bool):
        return float(value)
    if tp is float and isinstance(value, str) and _SCIENTIFIC.fullmatch(value.strip()):
        return float(value)  # YAML 1.1 reads '1e-4' as a string
    if tp is str and isinstance(value, str | int | float | bool):
        return str(value)
    if tp is Any or (
        isinstance(tp, type) and tp not in (bool, int, float, str) and isinstance(value, tp)
    ):
        return value
    raise _Mismatch


def _merge(
    cls: type, data: dict[str, Any], update: Mapping[Any, Any], root: type, prefix: str = ""
) -> None:
    """Validate ``update`` against dataclass ``cls`` and deep-merge it into ``data``.

    ``root`` is the top-level schema (for suggestions), ``prefix`` the dotted path of
    ``cls`` in it. A key holding dots (``tabular.lr: 0.1``) is a path into sections.
    """
    for raw_key, value in update.items():
        name = str(raw_key)
        if "." in name:
            name, rest = name.split(".", 1)
            value = {rest: value}
        key = prefix + name
        hints = _hints(cls)
        tp = hints.get(name)
        if tp is None or (name != str(raw_key) and not _is_section(tp)):
            raise _unknown(prefix + str(raw_key), root)
        if _is_section(tp):
            if not isinstance(value, Mapping):
                example = f"{key}.{next(iter(_hints(tp)))}"
                raise ConfigError(
                    f"config key '{key}' is a section, not a value (set e.g. '{example}')"
                )
            _merge(tp, data[name], value, root, key + ".")
            continue
        try:
            data[name] = _coerce(value, tp)
        except _Mismatch:
            raise ConfigError(
                f"config key '{key}' expects {_type_name(tp)}, got {_show(value)}"
            ) from None


def _build(cls: type, data: Mapping[str, Any]) -> Any:
    """Construct dataclass ``cls`` from an already validated nested dict."""
    kwargs = {
        name: _build(tp, data[name]) if _is_section(tp) else data[name]
        for name, tp in _hints(cls).items()
    }
    return cls(**kwargs)


def _read_yaml(path: str | Path) -> Mapping[Any, Any]:
    """Read a YAML preset file; an empty file is an empty mapping."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = getattr(exc, "strerror", None) or str(exc)
        raise ConfigError(f"cannot read config file '{path}': {reason}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        reason = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
        raise ConfigError(f"invalid YAML in '{path}': {reason}{where}") from None
    if data is None:
        return {}
    if not isinstance(data, Mapping):
        raise ConfigError(
            f"config file '{path}' must hold a mapping at top level, got {type(data).__name__}"
        )
    return data


def _leaf_type(schema: type, key: str) -> Any:
    """The type of dotted ``key`` in ``schema``, or None if there is no such key."""
    cls: Any = schema
    for name in key.split("."):
        if not _is_section(cls) or name not in _hints(cls):
            return None
        cls = _hints(cls)[name]
    return cls


def _parse_override(override: str, schema: type) -> tuple[str, Any]:
    """Split ``a.b=value`` on the first '=' and parse the value for the key's type.

    Values for ``str`` fields (and ``str | None``) are kept as the raw text; others
    are parsed with ``yaml.safe_load``, falling back to the raw text on a YAML error.
    """
    key, sep, raw = override.partition("=")
    key = key.strip()
    if not sep or not key or "" in key.split("."):
        raise ConfigError(f"malformed override {_show(override)} (expected key=value)")
    tp = _leaf_type(schema, key)
    if tp is str or (get_origin(tp) in (Union, types.UnionType) and str in get_args(tp)):
        return key, raw
    try:
        return key, yaml.safe_load(raw)
    except yaml.YAMLError:
        return key, raw


def _to_data(value: Any, plain: bool) -> Any:
    """Sections of a config as nested dicts; with ``plain``, tuples become lists too."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _to_data(getattr(value, f.name), plain) for f in dataclasses.fields(value)}
    if plain and isinstance(value, list | tuple):
        return [_to_data(v, plain) for v in value]
    return value


# ------------------------------------------------------------------------ public API


def config_to_dict(cfg: Any) -> dict[str, Any]:
    """A config as a plain nested dict (tuples become lists), ready for YAML."""
    return _to_data(cfg, plain=True)


def config_from_dict(d: Mapping[str, Any], schema: type = Config) -> Any:
    """Build a frozen config from a (possibly partial) nested dict, validating it.

    Keys missing from ``d`` keep their defaults.

    Raises:
        ConfigError: on an unknown key or an ill-typed value.
    """
    if not isinstance(d, Mapping):
        raise ConfigError(f"config must be a mapping, got {type(d).__name__}")
    data = _to_data(schema(), plain=False)
    _merge(schema, data, d, schema)
    return _build(schema, data)


def load_config(
    presets: Sequence[str | Path] = (), overrides: Sequence[str] = (), schema: type = Config
) -> Any:
    """Resolve a config: schema defaults, then YAML presets in order, then overrides in order.

    Args:
        presets: YAML files; each may set any subset of keys as nested mappings.
        overrides: ``a.b=value`` strings, split on the first '='; the value is YAML
            (``0.05``, ``true``, ``null``, ``[1, 2]``), kept as raw text for str fields.
        schema: the top-level config dataclass.

    Returns:
        A frozen instance of ``schema``.

    Raises:
        ConfigError: on any problem, with one line naming the file or key at fault.
    """
    data = _to_data(schema(), plain=False)
    for path in presets:
        update = _read_yaml(path)
        try:
            _merge(schema, data, update, schema)
        except ConfigError as exc:
            raise ConfigError(f"{path}: {exc}") from None
    for override in overrides:
        key, value = _parse_override(override, schema)
        _merge(schema, data, {key: value}, schema)
    return _build(schema, data)


def save_config(cfg: Any, path: str | Path) -> None:
    """Write ``cfg`` as YAML to ``path`` atomically (temp file in the same folder, then
    ``os.replace``), creating the folder if needed. Multi-line strings use block style."""
    text = yaml.dump(config_to_dict(cfg), Dumper=_Dumper, sort_keys=False, allow_unicode=True)
    atomic_write_text(path, text)


class _Dumper(yaml.SafeDumper):
    """SafeDumper writing multi-line strings (ASCII layouts) as literal blocks."""


def _represent_str(dumper: yaml.SafeDumper, value: str) -> yaml.ScalarNode:
    style = "|" if "\n" in value else None
    return dumper.represent_scalar("tag:yaml.org,2002:str", value, style=style)


_Dumper.add_representer(str, _represent_str)


def config_get(cfg: Any, key: str) -> Any:
    """The value (or section) at dotted ``key``, e.g. ``config_get(cfg, "tabular.lr")``."""
    value = cfg
    for name in key.split("."):
        if not dataclasses.is_dataclass(value) or name not in _hints(type(value)):
            raise _unknown(key, type(cfg))
        value = getattr(value, name)
    return value


def describe(cfg_cls: type = Config, prefix: str = "") -> list[tuple[str, str, Any, str]]:
    """``(dotted key, type name, default, help)`` for every leaf field, for CLI help."""
    rows = []
    defaults = cfg_cls()
    for f in dataclasses.fields(cfg_cls):
        tp = _hints(cfg_cls)[f.name]
        if _is_section(tp):
            rows.extend(describe(tp, f"{prefix}{f.name}."))
        else:
            value = getattr(defaults, f.name)
            rows.append((prefix + f.name, _type_name(tp), value, f.metadata.get("help", "")))
    return rows


def _yaml_scalar(value: Any) -> str:
    """``value`` as one line of YAML (flow style for sequences)."""
    text = yaml.safe_dump({"k": _to_yaml_value(value)}, default_flow_style=True, width=10**6)
    return text.strip()[len("{k: ") : -1]


def _to_yaml_value(value: Any) -> Any:
    return [_to_yaml_value(v) for v in value] if isinstance(value, tuple | list) else value


def defaults_yaml(cfg_cls: type = Config) -> str:
    """The text of ``configs/defaults.yaml``: every key of the schema with its default and
    its help text as a comment. The dataclasses are the one source of the defaults; the
    file is generated from them (``tests/test_config.py`` checks that it is up to date)::

        python -c "from dreamer_lvs.config import defaults_yaml; print(defaults_yaml(), end='')" \\
            > configs/defaults.yaml
    """
    lines = [
        "# Every config key with its default, generated from the dataclasses of",
        "# dreamer_lvs/config.py (defaults_yaml); edit those, not this file. Later presets",
        "# (configs/world/*.yaml, configs/size/*.yaml) and overrides (--set a.b=value) win.",
    ]

    def emit(cls: type, indent: str) -> None:
        defaults = cls()
        for f in dataclasses.fields(cls):
            tp = _hints(cls)[f.name]
            if _is_section(tp):
                lines.extend(["", f"{indent}{f.name}:  # {f.metadata.get('help', '')}".rstrip()])
                emit(tp, indent + "  ")
            else:
                entry = f"{indent}{f.name}: {_yaml_scalar(getattr(defaults, f.name))}"
                lines.append(f"{entry:<27} # {f.metadata.get('help', '')}".rstrip(" #"))

    lines.append("")
    emit(cfg_cls, "")
    return "\n".join(lines) + "\n"


def preset_path(kind: str, name: str) -> Path | None:
    """Path of ``configs/{kind}/{name}.yaml`` if that file exists, else None."""
    path = CONFIG_DIR / kind / f"{name}.yaml"
    return path if path.is_file() else None


def default_presets(world: str) -> list[Path]:
    """``[configs/defaults.yaml, configs/world/{world}.yaml]``, each only if it exists."""
    defaults = CONFIG_DIR / "defaults.yaml"
    found = [defaults] if defaults.is_file() else []
    world_preset = preset_path("world", world)
    return found + ([world_preset] if world_preset else [])


def train_presets(world: str, size: str | None = None) -> list[Path]:
    """The presets of a Dreamer-family run, in merge order: defaults, the world's preset
    (which sizes the run for that world), then a size preset if one is named (``tiny`` for
    tests, ``xs`` for like-for-like speed, ...: it wins over the world's dimensions and
    step counts). The method is chosen by ``train.method``, not by a preset.

    Raises:
        ConfigError: an unknown size, naming the known ones.
    """
    presets = default_presets(world)
    if size is not None:
        size_preset = preset_path("size", size)
        if size_preset is None:
            known = sorted(p.stem for p in (CONFIG_DIR / "size").glob("*.yaml"))
            raise ConfigError(f"unknown size '{size}' (known: {', '.join(known)})")
        presets.append(size_preset)
    return presets


def resolve_config(world: str, config_files: Sequence[str], overrides: Sequence[str]) -> Config:
    """A tabular or comparison run's config: presets (defaults, world, then the user's
    files), then ``--set`` overrides, with ``env.name`` set to the world's short name.

    Raises:
        ValueError: an unknown world.
        ConfigError: ``env.name`` set to another world, or any invalid key or value.
    """
    name = worlds.spec(world).short
    for override in overrides:
        key, _, value = override.partition("=")
        if key.strip() == "env.name" and value.strip() not in (name, worlds.spec(world).id):
            raise ConfigError(f"use --env to choose the world, not --set {override}")
    return load_config([*default_presets(name), *config_files], [*overrides, f"env.name={name}"])
