"""Config composition from the real conf/, and validation of values."""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.errors import ConfigCompositionException
from omegaconf import OmegaConf
from omegaconf.errors import ConfigAttributeError, ValidationError

from circle_agent.run.config import CONF_DIR, ConfigError, from_container, to_container, validate
from tests.conftest import compose_config

APP_GROUPS = {"maze", "study"}
"""Groups of the other entry points' configs (``conf/maze.yaml``, the studies), not of training."""
GROUPS = sorted(p.name for p in Path(CONF_DIR).iterdir() if p.is_dir() and p.name not in APP_GROUPS)


def group_options():
    for group in GROUPS:
        for option in sorted((Path(CONF_DIR) / group).glob("*.yaml")):
            yield f"{group}={option.stem}"


def test_groups_are_the_documented_ones():
    assert set(GROUPS) >= {
        "env",
        "reward",
        "network",
        "loss",
        "exploration",
        "collector",
        "replay_buffer",
        "optim",
        "logger",
        "eval",
        "experiment",
    }


@pytest.mark.parametrize("override", list(group_options()))
def test_every_option_composes_and_validates(override):
    cfg = compose_config([override])
    validate(cfg)
    group, option = override.split("=")
    values = OmegaConf.load(Path(CONF_DIR) / group / f"{option}.yaml")
    values.pop("defaults", None)
    # The option's own values are what the composed config holds.
    target = cfg if group == "experiment" else cfg[group]
    for key, value in OmegaConf.to_container(values).items():
        if isinstance(value, dict):
            for sub_key, sub_value in value.items():
                assert _plain(target[key][sub_key]) == sub_value, f"{key}.{sub_key}"
        elif isinstance(value, str) and value.startswith("${."):
            # A sibling interpolation, e.g. position_scale: ${.radius}.
            assert target[key] == target[value[3:-1]], key
        else:
            assert _plain(target[key]) == value, key


def _plain(value):
    if hasattr(value, "name") and not isinstance(value, str):
        return value.name  # an enum choice, written by name in YAML
    return OmegaConf.to_container(value) if OmegaConf.is_config(value) else value


def test_default_config_values():
    cfg = compose_config()
    assert cfg.env.n_actions == 21 and cfg.env.radius == 3.0
    assert cfg.env.obs.name == "xy_heading"
    assert list(cfg.network.num_cells) == [100, 100]
    assert cfg.logger.kind == "wandb"


def test_report_preset_is_the_reports_setup():
    cfg = compose_config(["experiment=report"])
    assert cfg.env.obs.name == "xy"
    assert cfg.env.max_steps == 5000
    assert cfg.optim.lr == 0.01
    assert cfg.replay_buffer.batch_size == 64
    assert (cfg.reward.cap, cfg.reward.floor) == (2.0, 0.3)
    assert list(cfg.network.num_cells) == [100, 100]


def test_loss_options_differ_in_double_dqn():
    assert not compose_config(["loss=dqn"]).loss.double_dqn
    assert compose_config(["loss=double_dqn"]).loss.double_dqn


def test_unknown_option_misspelled_key_and_wrong_type_fail_at_compose():
    with pytest.raises(ConfigCompositionException, match="reward/nope"):
        compose_config(["reward=nope"])
    with pytest.raises(ConfigCompositionException) as info:
        compose_config(["env.lienar_speed=1.0"])
    assert "lienar_speed" in str(info.value.__cause__) or "lienar_speed" in str(info.value)
    with pytest.raises((ConfigCompositionException, ValidationError)) as info:
        compose_config(["optim.lr=fast"])
    assert "optim.lr" in str(info.value) or "optim.lr" in str(info.value.__cause__)


BAD_VALUES = [
    ("env.n_actions=1", "env.n_actions"),
    ("env.omega_min=1.0", "env.omega_min"),
    ("env.linear_speed=0", "env.linear_speed"),
    ("env.linear_speed=-0.2", "env.linear_speed"),
    ("env.radius=0", "env.radius"),
    ("env.radius=10", "env.radius"),
    ("env.max_steps=0", "env.max_steps"),
    ("env.control_timestep=0.015", "env.control_timestep"),
    ("replay_buffer.batch_size=0", "replay_buffer.batch_size"),
    ("replay_buffer.batch_size=200000", "replay_buffer.batch_size"),
    ("optim.lr=0", "optim.lr"),
    ("optim.lr=-0.001", "optim.lr"),
    ("loss.gamma=1.0", "loss.gamma"),
    ("loss.gamma=-0.1", "loss.gamma"),
    ("loss.n_steps=0", "loss.n_steps"),
    ("eval.interval=0", "eval.interval"),
    ("eval.window_start=5000", "eval.window_start"),
    ("eval.steps=400", "eval.steps"),  # the default window starts at step 500
    ("eval.window_start=-1", "eval.window_start"),
    ("exploration.eps_end=1.5", "exploration.eps_end"),
    ("collector.frames_per_batch=0", "collector.frames_per_batch"),
    ("network.num_cells=[100,0]", "network.num_cells[1]"),
]


@pytest.mark.parametrize(("override", "key"), BAD_VALUES)
def test_values_that_make_no_sense_name_the_field(override, key):
    cfg = compose_config([override])
    with pytest.raises(ConfigError) as info:
        validate(cfg)
    message = str(info.value)
    assert message.startswith(key + " ") and "\n" not in message


def test_saved_config_round_trips_with_its_schemas():
    cfg = compose_config(["replay_buffer=prioritized", "logger=csv", "experiment=report"])
    data = to_container(cfg)
    rebuilt = from_container(data)
    assert to_container(rebuilt) == data
    assert OmegaConf.get_type(rebuilt.replay_buffer).__name__ == "PrioritizedReplayBufferConfig"
    with pytest.raises(ConfigAttributeError, match="lienar_speed"):
        rebuilt.env.lienar_speed = 1.0


@pytest.mark.parametrize(
    ("config", "overrides"),
    [("maze", ["maze=1d"]), ("maze", ["maze=2d", "maze.targets=[[0,4],[2,0]]"]), ("noise", [])],
)
def test_the_other_entry_points_configs_compose(config, overrides):
    importlib.import_module(f"circle_agent.{config}.__main__")  # registers its root schema
    with initialize_config_dir(str(CONF_DIR), version_base=None):
        cfg = compose(config, overrides=overrides)
    assert cfg.logger.kind == "wandb"  # pictures go to an offline wandb run by default
    if config == "maze":
        assert cfg.maze.layout in ("1d", "2d") and cfg.gamma == 0.9


def test_a_task_refuses_an_override_of_a_group_it_is_not_built_from():
    maze = compose_config(["env=maze1d"])
    with pytest.raises(ConfigError, match=r"^reward=tangential_soft: env maze has no reward"):
        validate(maze, ["env=maze1d", "reward=tangential_soft"])
    with pytest.raises(ConfigError, match=r"^goal.radius=2: env maze has no goal"):
        validate(maze, ["goal.radius=2"])
    validate(maze, ["env=maze1d", "seed=3"])  # its own groups pass
    turtlebot = compose_config(["reward=tangential_soft", "goal=random"])
    validate(turtlebot, ["reward=tangential_soft", "goal=random"])


@pytest.mark.parametrize(
    ("override", "message"),
    [("+foo=1", "foo: no such key; the keys: checkpoint"),
     ("+optim.lrr=1", "optim.lrr: no such key in optim (did you mean optim.lr?)"),
     ("++optim.bar=1", "optim.bar: no such key in optim;")],
)
def test_a_key_added_with_plus_that_no_schema_has_is_refused_by_name(override, message):

    with pytest.raises(ConfigError) as error:
        validate(compose_config([override]), [override])
    assert str(error.value).startswith(message)


def test_plus_on_a_key_the_schema_has_passes():
    cfg = validate(compose_config(["++optim.lr=0.002"]), ["++optim.lr=0.002"])
    assert cfg.optim.lr == 0.002
