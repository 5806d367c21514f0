"""Tests for dreamer_lvs.config: presets, overrides, validation, saving."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import yaml

from dreamer_lvs.config import (
    CONFIG_DIR,
    Config,
    ConfigError,
    EnvConfig,
    config_from_dict,
    config_get,
    config_to_dict,
    default_presets,
    defaults_yaml,
    describe,
    load_config,
    preset_path,
    save_config,
)


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def leaf_keys(d: dict, prefix: str = "") -> set[str]:
    keys = set()
    for k, v in d.items():
        keys |= leaf_keys(v, f"{prefix}{k}.") if isinstance(v, dict) else {prefix + k}
    return keys


# ------------------------------------------------------------------------- presets


def test_no_presets_gives_defaults():
    assert load_config() == Config()


def test_defaults_yaml_equals_dataclass_defaults():
    path = CONFIG_DIR / "defaults.yaml"
    assert load_config([path]) == Config()
    raw = yaml.safe_load(path.read_text())
    assert leaf_keys(raw) == leaf_keys(config_to_dict(Config())), "defaults.yaml misses keys"


def test_defaults_yaml_is_generated_from_the_dataclasses():
    """The dataclasses are the one source of the defaults; the YAML file is their print."""
    regenerate = (
        'configs/defaults.yaml is out of date: python -c "from dreamer_lvs.config import '
        "defaults_yaml; print(defaults_yaml(), end='')\" > configs/defaults.yaml"
    )
    assert (CONFIG_DIR / "defaults.yaml").read_text() == defaults_yaml(), regenerate


@pytest.mark.parametrize("world, episodes, tie", [("cliff", 3000, 0.0), ("gathering", 10000, 0.05)])
def test_world_presets(world, episodes, tie):
    presets = default_presets(world)
    assert presets == [CONFIG_DIR / "defaults.yaml", CONFIG_DIR / "world" / f"{world}.yaml"]
    cfg = load_config(presets)
    assert cfg.env.name == world
    assert cfg.tabular.episodes == episodes
    assert cfg.lvs.tie == tie  # README, "Near ties": the Gathering default


def test_preset_path_missing():
    assert preset_path("world", "no_such_world") is None
    assert default_presets("no_such_world") == [CONFIG_DIR / "defaults.yaml"]


def test_preset_merge_order_later_wins(tmp_path):
    a = write(tmp_path, "a.yaml", "seed: 1\ntabular: {lr: 0.1, episodes: 7}\n")
    b = write(tmp_path, "b.yaml", "tabular:\n  lr: 0.2\nenv: {obs: pixels}\n")
    cfg = load_config([a, b])
    assert cfg.seed == 1
    assert cfg.tabular.lr == 0.2
    assert cfg.tabular.episodes == 7  # deep merge keeps the sibling from a.yaml
    assert cfg.env.obs == "pixels"
    assert cfg.tabular.epsilon == Config().tabular.epsilon
    assert load_config([b, a]).tabular.lr == 0.1


def test_preset_dotted_keys_and_empty_file(tmp_path):
    a = write(tmp_path, "a.yaml", "tabular.lr: 0.5\n")
    empty = write(tmp_path, "empty.yaml", "# nothing\n")
    assert load_config([a, empty]).tabular.lr == 0.5


def test_overrides_win_over_presets(tmp_path):
    a = write(tmp_path, "a.yaml", "seed: 1\n")
    assert load_config([a], ["seed=2", "seed=3"]).seed == 3


# ----------------------------------------------------------------------- overrides


def test_overrides_typed():
    cfg = load_config(
        overrides=[
            "tabular.lr=0.5",
            "tabular.epsilon=1",  # an int is fine for a float field
            "tabular.episodes=12",
            "env.horizon=200",
            "env.slip_prob=0",
            "seed=7",
        ]
    )
    assert cfg.tabular.lr == 0.5
    assert isinstance(cfg.tabular.epsilon, float) and cfg.tabular.epsilon == 1.0
    assert cfg.tabular.episodes == 12 and isinstance(cfg.tabular.episodes, int)
    assert cfg.env.horizon == 200
    assert cfg.seed == 7
    assert load_config(overrides=["env.horizon=200", "env.horizon=null"]).env.horizon is None
    for null in ("None", "~"):
        assert load_config(overrides=["env.horizon=5", f"env.horizon={null}"]).env.horizon is None


def test_override_strings_keep_raw_text():
    layout = "#####\n#S.G#\n#a=b#\n#####"
    cfg = load_config(overrides=[f"env.layout={layout}", "env.name=1e3", "logdir=007"])
    assert cfg.env.layout == layout  # split only on the first '='
    assert cfg.env.name == "1e3"
    assert cfg.logdir == "007"
    assert load_config(overrides=["env.layout=null"]).env.layout is None
    assert load_config(overrides=["env.name= spaced "]).env.name == " spaced "


@dataclass(frozen=True)
class _Extra:
    flag: bool = field(default=False, metadata={"help": "A bool."})
    sizes: tuple[int, ...] = field(default=(1, 2), metadata={"help": "Int tuple."})
    pair: tuple[str, float] = field(default=("a", 1.0), metadata={"help": "Fixed tuple."})
    names: list[str] = field(default_factory=list, metadata={"help": "A list."})


@dataclass(frozen=True)
class _Schema:
    seed: int = field(default=0, metadata={"help": "Seed."})
    extra: _Extra = field(default_factory=_Extra, metadata={"help": "Section."})


def test_generic_schema_bool_tuple_list():
    cfg = load_config(
        overrides=[
            "extra.flag=true",
            "extra.sizes=[3, 4, 5]",
            "extra.pair=[b, 2]",
            "extra.names=[x, 1]",
        ],
        schema=_Schema,
    )
    assert cfg.extra.flag is True
    assert cfg.extra.sizes == (3, 4, 5)
    assert cfg.extra.pair == ("b", 2.0)
    assert cfg.extra.names == ["x", "1"]
    with pytest.raises(ConfigError, match=r"'extra.flag' expects bool, got 1"):
        load_config(overrides=["extra.flag=1"], schema=_Schema)
    with pytest.raises(ConfigError, match=r"'extra.sizes' expects tuple\[int, \.\.\.\]"):
        load_config(overrides=["extra.sizes=[1, 2.5]"], schema=_Schema)
    with pytest.raises(ConfigError, match=r"'extra.pair' expects"):
        load_config(overrides=["extra.pair=[a, 1, 2]"], schema=_Schema)
    with pytest.raises(ConfigError, match=r"did you mean 'extra.flag'"):
        load_config(overrides=["extra.flg=true"], schema=_Schema)


# ---------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    "override, suggestion",
    [
        ("tabular.lrr=0.1", "tabular.lr"),
        ("tabullar.lr=0.1", "tabular.lr"),
        ("env.slip=0.1", "env.slip_prob"),
        ("lr=0.1", "tabular.lr"),
        ("tabulr=1", "tabular"),
        ("seed.x=1", "seed"),
    ],
)
def test_unknown_key_suggests_nearest(override, suggestion):
    key = override.split("=")[0]
    with pytest.raises(ConfigError) as info:
        load_config(overrides=[override])
    assert str(info.value) == f"unknown config key '{key}' (did you mean '{suggestion}'?)"


def test_unknown_key_in_preset_names_file(tmp_path):
    bad = write(tmp_path, "bad.yaml", "tabular:\n  epsilonn: 0.1\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml.*'tabular\.epsilonn'.*'tabular\.epsilon'"):
        load_config([bad])


@pytest.mark.parametrize(
    "override, message",
    [
        ("tabular.lr=abc", "config key 'tabular.lr' expects float, got 'abc'"),
        ("tabular.lr=true", "config key 'tabular.lr' expects float, got True"),
        ("tabular.episodes=3.0", "config key 'tabular.episodes' expects int, got 3.0"),
        ("tabular.episodes=2.5", "config key 'tabular.episodes' expects int, got 2.5"),
        ("tabular.episodes=false", "config key 'tabular.episodes' expects int, got False"),
        ("tabular.episodes=null", "config key 'tabular.episodes' expects int, got None"),
        ("env.horizon=ten", "config key 'env.horizon' expects int | None, got 'ten'"),
        ("env.horizon=[1", "config key 'env.horizon' expects int | None, got '[1'"),
        ("env.name=[a, b]", None),  # a str field keeps the raw text: no error
    ],
)
def test_wrong_type(override, message):
    if message is None:
        assert load_config(overrides=[override]).env.name == "[a, b]"
        return
    with pytest.raises(ConfigError) as info:
        load_config(overrides=[override])
    assert str(info.value) == message


def test_wrong_type_in_preset(tmp_path):
    bad = write(tmp_path, "bad.yaml", "env:\n  name: [a, b]\n")
    with pytest.raises(ConfigError, match=r"'env.name' expects str, got \['a', 'b'\]"):
        load_config([bad])


def test_setting_a_section_is_an_error(tmp_path):
    with pytest.raises(ConfigError, match=r"config key 'env' is a section"):
        load_config(overrides=["env=3"])
    bad = write(tmp_path, "bad.yaml", "tabular: 5\n")
    with pytest.raises(ConfigError, match=r"config key 'tabular' is a section"):
        load_config([bad])


@pytest.mark.parametrize("override", ["foo", "=3", "a..b=1", ".a=1", "a.=1", " =1"])
def test_malformed_override(override):
    with pytest.raises(ConfigError) as info:
        load_config(overrides=[override])
    assert str(info.value) == f"malformed override {override!r} (expected key=value)"


def test_invalid_yaml_file(tmp_path):
    bad = write(tmp_path, "bad.yaml", "env: {name: cliff\nseed: [\n")
    with pytest.raises(ConfigError) as info:
        load_config([bad])
    message = str(info.value)
    assert message.startswith(f"invalid YAML in '{bad}': ")
    assert "\n" not in message


@pytest.mark.parametrize("text, kind", [("- 1\n- 2\n", "list"), ("3\n", "int"), ("hi\n", "str")])
def test_non_mapping_yaml_file(tmp_path, text, kind):
    bad = write(tmp_path, "bad.yaml", text)
    with pytest.raises(ConfigError, match=rf"must hold a mapping at top level, got {kind}$"):
        load_config([bad])


def test_unreadable_file(tmp_path):
    missing = tmp_path / "x.yaml"
    with pytest.raises(ConfigError) as info:
        load_config([missing])
    assert str(info.value) == f"cannot read config file '{missing}': No such file or directory"
    with pytest.raises(ConfigError, match=r"cannot read config file"):
        load_config([tmp_path])  # a folder


def test_config_error_is_value_error():
    assert issubclass(ConfigError, ValueError)


# ------------------------------------------------------------------ dicts and saving


def test_save_load_round_trip(tmp_path):
    layout = "#####\n#S.G#\n#####\n"
    cfg = load_config(overrides=[f"env.layout={layout}", "tabular.lr=0.125", "env.horizon=9"])
    path = tmp_path / "run" / "config.yaml"
    save_config(cfg, path)
    assert load_config([path]) == cfg
    assert config_from_dict(yaml.safe_load(path.read_text())) == cfg
    assert sorted(p.name for p in path.parent.iterdir()) == ["config.yaml"]  # no temp left
    save_config(Config(), path)  # overwrite in place
    assert load_config([path]) == Config()


def test_dict_round_trip_and_validation():
    cfg = load_config(overrides=["seed=3", "env.obs=pixels"])
    d = config_to_dict(cfg)
    assert d["env"]["obs"] == "pixels" and isinstance(d["tabular"], dict)
    assert config_from_dict(d) == cfg
    assert config_from_dict({"tabular": {"lr": 1}}).tabular.lr == 1.0  # partial dict
    with pytest.raises(ConfigError, match=r"did you mean 'env.obs'"):
        config_from_dict({"env": {"obss": "pixels"}})
    with pytest.raises(ConfigError, match=r"expects int"):
        config_from_dict({"seed": "1"})
    with pytest.raises(ConfigError, match=r"'lvs.prior_at' must be revisit or self_loop"):
        load_config(overrides=["lvs.prior_at=loops"])
    with pytest.raises(ConfigError, match=r"'lvs.tie' must be >= 0"):
        load_config(overrides=["lvs.tie=-0.1"])
    tuple_cfg = load_config(overrides=["extra.sizes=[7]"], schema=_Schema)
    assert config_to_dict(tuple_cfg)["extra"]["sizes"] == [7]
    assert config_from_dict(config_to_dict(tuple_cfg), schema=_Schema) == tuple_cfg


def test_frozen():
    cfg = load_config()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.seed = 1
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.tabular.lr = 1.0


def test_config_get():
    cfg = load_config(overrides=["tabular.lr=0.25"])
    assert config_get(cfg, "tabular.lr") == 0.25
    assert config_get(cfg, "seed") == 0
    assert isinstance(config_get(cfg, "env"), EnvConfig)
    with pytest.raises(ConfigError, match=r"did you mean 'tabular.lr'"):
        config_get(cfg, "tabular.lrr")


def test_describe_covers_every_leaf_with_help():
    rows = {
        key: (type_name, default, help_text) for key, type_name, default, help_text in describe()
    }
    assert set(rows) == leaf_keys(config_to_dict(Config()))
    assert all(help_text for _, _, help_text in rows.values())
    assert rows["env.horizon"][:2] == ("int | None", None)
    assert rows["tabular.lr"][:2] == ("float", 0.05)


def test_world_options_reach_the_worlds_that_take_them():
    from dreamer_lvs.envs import make_env

    cfg = load_config([], ["env.name=youbot", "env.camera=onboard"])
    env = make_env(cfg)
    assert env.unwrapped.camera == "onboard"
    env.close()
    default = make_env(load_config([], ["env.name=youbot"]))
    assert default.unwrapped.camera == "overhead"  # null: the world's own default
    default.close()
    with pytest.raises(ValueError, match="env.camera does not apply to the world 'cliff'"):
        make_env(load_config([], ["env.camera=onboard"]))
    with pytest.raises(ConfigError, match="env.control"):
        load_config([], ["env.control=joints"])
