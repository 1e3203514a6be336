"""Typed configuration: dataclass schemas for every Hydra group, and validation.

Each config group in ``conf/`` has a schema here, registered in Hydra's
``ConfigStore`` under ``schema/<group>/<name>``; each YAML option starts with
``defaults: [/schema/<group>@_here_: <name>]``. Hydra then rejects unknown
keys, wrong types and unknown options at start-up, naming the key.
:func:`validate` adds the checks a type cannot express (ranges, orderings)
and raises :class:`ConfigError` with a one-line message naming the field.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf

from circle_agent.maze.layouts import make_layout

CONF_DIR = Path(__file__).resolve().parent.parent / "conf"
"""The project's ``conf/`` directory (the package is installed editable)."""


class ConfigError(ValueError):
    """A configuration value that makes no sense; the message names the field."""


# ---------------------------------------------------------------- choices


class Observation(Enum):
    """What the Q network sees: ``xy`` as in the report, or position and heading."""

    xy = "xy"
    xy_heading = "xy_heading"


class Activation(Enum):
    relu = "relu"
    tanh = "tanh"
    elu = "elu"


class LossFunction(Enum):
    l2 = "l2"
    smooth_l1 = "smooth_l1"
    l1 = "l1"


class TargetUpdate(Enum):
    soft = "soft"
    hard = "hard"


class EvalRollout(Enum):
    """How greedy evaluations are stepped (see ``circle_agent.evaluate.Evaluator``)."""

    mujoco = "mujoco"
    torchrl = "torchrl"


class StartMethod(Enum):
    """How ``collector=multi|async`` start their worker processes (``multiprocessing``)."""

    fork = "fork"
    spawn = "spawn"
    forkserver = "forkserver"


class StopWhen(Enum):
    """``circling`` (or ``success``): stop at the first successful evaluation."""

    never = "never"
    circling = "circling"
    success = "success"


# ---------------------------------------------------------------- groups


@dataclass
class EnvConfig:
    """Base of the ``env`` group."""

    name: str = MISSING


@dataclass
class TurtleBotEnvConfig(EnvConfig):
    """The dm_control TurtleBot circle task (``envs/turtlebot.py``)."""

    name: str = "turtlebot"
    linear_speed: float = 0.3
    omega_min: float = -1.0
    omega_max: float = 1.0
    n_actions: int = 21
    radius: float = 3.0
    arena_half_width: float = 10.0
    control_timestep: float = 0.1
    physics_timestep: float = 0.01
    max_steps: int = 500
    random_heading: bool = True
    start_radius: float = 6.0
    num_robots: int = 32
    obs: Observation = Observation.xy_heading
    position_scale: float = 3.0


@dataclass
class MazeEnvConfig(EnvConfig):
    """A maze of the talk (``circle_agent/maze``), trained through the DQN pipeline."""

    name: str = "maze"
    layout: str = "1d"
    targets: list[list[int]] = field(default_factory=lambda: [[5, 0]])
    random_start: bool = True
    max_steps: int = 20
    num_robots: int = 8


@dataclass
class RewardConfig:
    """Base of the ``reward`` group."""

    kind: str = MISSING


@dataclass
class InverseRewardConfig(RewardConfig):
    """``min(1 / |R - r|, cap)``, zero below ``floor`` (report Fig. 3)."""

    kind: str = "inverse"
    cap: float = 10.0
    floor: float = 0.0


@dataclass
class SparseBandRewardConfig(RewardConfig):
    """1 within ``band`` metres of the circle, else 0."""

    kind: str = "sparse_band"
    band: float = 0.25


@dataclass
class NetworkConfig:
    """The Q network: an MLP from the observation to one value per action."""

    num_cells: list[int] = field(default_factory=lambda: [100, 100])
    activation: Activation = Activation.relu


@dataclass
class LossConfig:
    """DQN loss, its value estimator and the target network update."""

    double_dqn: bool = True
    loss_function: LossFunction = LossFunction.l2
    gamma: float = 0.97
    target_update: TargetUpdate = TargetUpdate.soft
    tau: float = 0.02
    hard_update_interval: int = 1000
    fast: bool = True
    """``TensorDQNLoss``, ``ForeachSoftUpdate``: torchrl's numbers on plain tensors, faster."""


@dataclass
class ExplorationConfig:
    """Base of the ``exploration`` group."""

    kind: str = MISSING


@dataclass
class EGreedyFramesConfig(ExplorationConfig):
    """torchrl ``EGreedyModule``: epsilon linear in collected frames."""

    kind: str = "egreedy_frames"
    eps_init: float = 1.0
    eps_end: float = 0.05
    annealing_frames: int = 50_000


class EpsilonProfile(Enum):
    linear = "linear"
    exponential = "exponential"


@dataclass
class EGreedyEpisodesConfig(ExplorationConfig):
    """Epsilon per environment from its episode index (report Fig. 4)."""

    kind: str = "egreedy_episodes"
    profile: EpsilonProfile = EpsilonProfile.exponential
    eps_init: float = 1.0
    eps_end: float = 0.05
    episodes: int = 100


@dataclass
class DirectionalConfig(EGreedyEpisodesConfig):
    """Report Sec. 3.2.1: random omegas of one sign only (+1: omega in [0, 1])."""

    kind: str = "directional"
    sign: int = 1


@dataclass
class PerlinExplorationConfig(EGreedyEpisodesConfig):
    """Random omegas follow Perlin noise of time: ``frequency`` lattice cells per step."""

    kind: str = "perlin"
    frequency: float = 0.05
    amplitude: float = 1.5


@dataclass
class CollectorConfig:
    """``collector=sync``: torchrl ``Collector`` over one environment."""

    kind: str = "sync"
    frames_per_batch: int = 256
    total_frames: int = 200_000
    init_random_frames: int = 1_024
    num_workers: int = 1


@dataclass
class WorkerCollectorConfig(CollectorConfig):
    """``collector=multi|async``: torchrl ``MultiSyncCollector``/``MultiAsyncCollector``."""

    kind: str = "multi"
    num_workers: int = 2
    start_method: StartMethod = StartMethod.fork
    """``fork``: a worker starts in a fraction of a second; ``spawn`` re-imports torch,
    torchrl and dm_control in every worker (seconds); torchrl's own default is ``spawn``."""


@dataclass
class RayCollectorConfig(CollectorConfig):
    """``collector=ray``: torchrl ``RayCollector``, ``num_workers`` collectors as Ray actors."""

    kind: str = "ray"
    num_workers: int = 2
    address: str | None = None
    """Ray cluster to join (``auto``, ``HOST:PORT``); ``None``: ``RAY_ADDRESS`` or a local Ray."""
    num_cpus_per_worker: float = 1.0


@dataclass
class ReplayBufferConfig:
    """``replay_buffer=uniform``: ``TensorDictReplayBuffer`` on ``LazyTensorStorage``."""

    kind: str = "uniform"
    size: int = 100_000
    batch_size: int = 256


@dataclass
class PrioritizedReplayBufferConfig(ReplayBufferConfig):
    """``replay_buffer=prioritized``: ``TensorDictPrioritizedReplayBuffer``."""

    kind: str = "prioritized"
    alpha: float = 0.6
    beta: float = 0.4


@dataclass
class OptimConfig:
    """Adam and the number of gradient updates per collected batch."""

    lr: float = 5e-3
    weight_decay: float = 0.0
    max_grad_norm: float | None = 10.0
    updates_per_batch: int = 32
    compile: bool = False
    """``torch.compile`` the loss (forward and backward); pays off in long runs."""


@dataclass
class LoggerConfig:
    """Base of the ``logger`` group (``none`` logs nothing)."""

    kind: str = MISSING


@dataclass
class WandbLoggerConfig(LoggerConfig):
    """torchrl ``WandbLogger``, always offline; the run folder is in the run dir."""

    kind: str = "wandb"
    project: str = "circle_agent"
    group: str | None = None


@dataclass
class EvalConfig:
    """Greedy evaluation rollouts and what counts as ``circling``."""

    interval: int = 5_000
    steps: int = 2_000
    rollout: EvalRollout = EvalRollout.mujoco
    window_start: int = 500
    circling_max_radius_error: float = 0.25
    circling_min_laps: float = 1.0
    video: bool = False
    video_every: int = 10
    video_width: int = 320
    video_height: int = 240


@dataclass
class CheckpointConfig:
    """Periodic checkpoints for resuming (``checkpoints/step-<frames>.pt``)."""

    interval: int = 20_000
    keep: int = 3
    replay_buffer: bool = False


@dataclass
class FiguresConfig:
    """The report's figures in ``<run dir>/figures/`` (``circle_agent/run_figures.py``)."""

    policy_map_episodes: list[int] = field(default_factory=lambda: [1, 10, 100])
    policy_map_resolution: int = 41
    extent: float = 6.0
    returns_window: int = 20


@dataclass
class TrainConfig:
    """Loop-level settings that belong to no component."""

    stop_when: StopWhen = StopWhen.never
    num_threads: int = 1
    progress_bar: bool = True


@dataclass
class Config:
    """The root config that ``conf/config.yaml`` composes."""

    seed: int = 0
    env: EnvConfig = MISSING
    reward: RewardConfig = MISSING
    network: NetworkConfig = MISSING
    loss: LossConfig = MISSING
    exploration: ExplorationConfig = MISSING
    collector: CollectorConfig = MISSING
    replay_buffer: ReplayBufferConfig = MISSING
    optim: OptimConfig = MISSING
    logger: LoggerConfig = MISSING
    eval: EvalConfig = MISSING
    checkpoint: CheckpointConfig = MISSING
    train: TrainConfig = field(default_factory=TrainConfig)
    figures: FiguresConfig = field(default_factory=FiguresConfig)
    resume: str | None = None


@dataclass
class MazeConfig:
    """A maze layout (``1d`` or ``2d``) and its targets ``[[x, y], ...]``."""

    layout: str = "1d"
    targets: list[list[int]] = field(default_factory=lambda: [[5, 0]])


@dataclass
class MazeAppConfig:
    """The root config of ``python -m circle_agent.maze`` (``conf/maze.yaml``)."""

    maze: MazeConfig = MISSING
    iterations: int = 1000
    gamma: float = 0.9
    seed: int = 0
    logger: LoggerConfig = MISSING


@dataclass
class NoiseAntsConfig:
    """Noise as velocity: ants turning to ``2 pi * noise(x, y, t)``."""

    count: int = 200
    steps: int = 300
    frequency: float = 0.25
    step_size: float = 0.05
    time_scale: float = 0.0
    gif: bool = True


@dataclass
class NoiseConfig:
    """The root config of ``python -m circle_agent.noise`` (``conf/noise.yaml``)."""

    seed: int = 0
    octaves: int = 1
    ants: NoiseAntsConfig = field(default_factory=NoiseAntsConfig)
    logger: LoggerConfig = MISSING


SCHEMAS: dict[str, dict[str, type]] = {
    "env": {"turtlebot": TurtleBotEnvConfig, "maze": MazeEnvConfig},
    "reward": {
        "inverse": InverseRewardConfig,
        "tangential": InverseRewardConfig,
        "sparse_band": SparseBandRewardConfig,
    },
    "network": {"mlp": NetworkConfig},
    "loss": {"dqn": LossConfig},
    "exploration": {
        "egreedy_frames": EGreedyFramesConfig,
        "egreedy_episodes": EGreedyEpisodesConfig,
        "directional": DirectionalConfig,
        "perlin": PerlinExplorationConfig,
    },
    "collector": {
        "sync": CollectorConfig,
        "multi": WorkerCollectorConfig,
        "async": WorkerCollectorConfig,
        "ray": RayCollectorConfig,
    },
    "replay_buffer": {
        "uniform": ReplayBufferConfig,
        "prioritized": PrioritizedReplayBufferConfig,
    },
    "optim": {"adam": OptimConfig},
    "logger": {"wandb": WandbLoggerConfig, "csv": LoggerConfig, "none": LoggerConfig},
    "eval": {"eval": EvalConfig},
    "checkpoint": {"checkpoint": CheckpointConfig},
}
"""Schemas per group, stored as ``schema/<group>/<name>`` in the ConfigStore.

Where a group has several schemas, the name is the value of the group's tag
field (``name`` for ``env``, ``kind`` otherwise), so a saved config finds its
schema again (:func:`from_container`).
"""


def register_configs() -> None:
    """Register the root schema and every group schema with Hydra (idempotent)."""
    store = ConfigStore.instance()
    store.store(name="config_schema", node=Config)
    store.store(name="noise_schema", node=NoiseConfig)
    store.store(name="maze_schema", node=MazeAppConfig)
    store.store(group="schema/maze", name="maze", node=MazeConfig)
    for group, schemas in SCHEMAS.items():
        for name, schema in schemas.items():
            store.store(group=f"schema/{group}", name=name, node=schema)


def _is_run_dir(path: str | None) -> bool:
    return bool(path) and (Path(path).expanduser() / "checkpoints").is_dir()


def _run_dir_or(resume: str | None, default: str) -> str:
    """``hydra.run.dir``: the resumed run's own dir, else the timestamped default.

    A ``resume=`` that is not a run dir gets the default, so Hydra writes
    nothing into it; the job then stops with a one-line error.
    """
    return str(resume) if _is_run_dir(resume) else default


def _output_subdir(resume: str | None, stamp: str) -> str:
    """``hydra.output_subdir``: keep a resumed run's original ``.hydra`` files."""
    return f".hydra/resume-{stamp}" if _is_run_dir(resume) else ".hydra"


register_configs()
OmegaConf.register_new_resolver("run_dir_or", _run_dir_or, replace=True)
OmegaConf.register_new_resolver("output_subdir", _output_subdir, replace=True)


# ---------------------------------------------------------------- validation


def _require(ok: bool, key: str, rule: str, value: Any) -> None:
    if not ok:
        raise ConfigError(f"{key} must be {rule} (got {value!r})")


def _validate_maze(env: DictConfig) -> None:
    try:
        make_layout(env.layout, env.targets)
    except ValueError as error:
        raise ConfigError(f"env.{str(error).removeprefix('maze.')}") from None
    _require(env.max_steps >= 1, "env.max_steps", ">= 1", env.max_steps)
    _require(env.num_robots >= 1, "env.num_robots", ">= 1", env.num_robots)


def _validate_env(env: DictConfig) -> None:
    if env.name == "maze":
        _validate_maze(env)
        return
    _require(env.linear_speed > 0, "env.linear_speed", "> 0", env.linear_speed)
    _require(env.n_actions >= 2, "env.n_actions", ">= 2", env.n_actions)
    _require(
        env.omega_min < env.omega_max,
        "env.omega_min",
        f"< env.omega_max = {env.omega_max}",
        env.omega_min,
    )
    _require(env.arena_half_width > 0, "env.arena_half_width", "> 0", env.arena_half_width)
    _require(
        0 < env.radius < env.arena_half_width,
        "env.radius",
        f"> 0 and < env.arena_half_width = {env.arena_half_width}",
        env.radius,
    )
    _require(env.physics_timestep > 0, "env.physics_timestep", "> 0", env.physics_timestep)
    substeps = env.control_timestep / env.physics_timestep
    _require(
        substeps >= 1 - 1e-9 and abs(substeps - round(substeps)) < 1e-6,
        "env.control_timestep",
        f"a positive multiple of env.physics_timestep = {env.physics_timestep}",
        env.control_timestep,
    )
    _require(env.max_steps >= 1, "env.max_steps", ">= 1", env.max_steps)
    _require(env.num_robots >= 1, "env.num_robots", ">= 1", env.num_robots)
    _require(env.position_scale > 0, "env.position_scale", "> 0", env.position_scale)
    _require(
        0 <= env.start_radius < env.arena_half_width,
        "env.start_radius",
        f">= 0 and < env.arena_half_width = {env.arena_half_width}",
        env.start_radius,
    )


def _validate_reward(reward: DictConfig) -> None:
    if reward.kind == "sparse_band":
        _require(reward.band > 0, "reward.band", "> 0", reward.band)
    if reward.kind in ("inverse", "tangential"):
        _require(reward.cap > 0, "reward.cap", "> 0", reward.cap)
        _require(reward.floor >= 0, "reward.floor", ">= 0", reward.floor)


def _validate_learning(cfg: DictConfig) -> None:
    for index, width in enumerate(cfg.network.num_cells):
        _require(width >= 1, f"network.num_cells[{index}]", ">= 1", width)
    loss = cfg.loss
    _require(0 <= loss.gamma < 1, "loss.gamma", "in [0, 1)", loss.gamma)
    _require(0 < loss.tau <= 1, "loss.tau", "in (0, 1]", loss.tau)
    _require(
        loss.hard_update_interval >= 1,
        "loss.hard_update_interval",
        ">= 1",
        loss.hard_update_interval,
    )
    optim = cfg.optim
    _require(optim.lr > 0 and math.isfinite(optim.lr), "optim.lr", "> 0", optim.lr)
    _require(optim.weight_decay >= 0, "optim.weight_decay", ">= 0", optim.weight_decay)
    if optim.max_grad_norm is not None:
        _require(optim.max_grad_norm > 0, "optim.max_grad_norm", "> 0 or null", optim.max_grad_norm)
    _require(
        optim.updates_per_batch >= 1, "optim.updates_per_batch", ">= 1", optim.updates_per_batch
    )
    rb = cfg.replay_buffer
    _require(rb.batch_size >= 1, "replay_buffer.batch_size", ">= 1", rb.batch_size)
    _require(
        rb.size >= rb.batch_size,
        "replay_buffer.batch_size",
        f"<= replay_buffer.size = {rb.size}",
        rb.batch_size,
    )
    if rb.kind == "prioritized":
        _require(rb.alpha >= 0, "replay_buffer.alpha", ">= 0", rb.alpha)
        _require(0 <= rb.beta <= 1, "replay_buffer.beta", "in [0, 1]", rb.beta)


def _validate_exploration(exploration: DictConfig) -> None:
    if exploration.kind == "directional":
        _require(exploration.sign in (-1, 1), "exploration.sign", "1 or -1", exploration.sign)
    if exploration.kind == "perlin":
        _require(exploration.frequency > 0, "exploration.frequency", "> 0", exploration.frequency)
        _require(exploration.amplitude > 0, "exploration.amplitude", "> 0", exploration.amplitude)
    if exploration.kind != "egreedy_frames":
        _require(exploration.episodes >= 1, "exploration.episodes", ">= 1", exploration.episodes)
    for key in ("eps_init", "eps_end"):
        value = exploration[key]
        _require(0 <= value <= 1, f"exploration.{key}", "in [0, 1]", value)
    _require(
        exploration.eps_end <= exploration.eps_init,
        "exploration.eps_end",
        f"<= exploration.eps_init = {exploration.eps_init}",
        exploration.eps_end,
    )
    if exploration.kind == "egreedy_frames":
        _require(
            exploration.annealing_frames >= 1,
            "exploration.annealing_frames",
            ">= 1",
            exploration.annealing_frames,
        )


def _validate_loop(cfg: DictConfig) -> None:
    col = cfg.collector
    _require(col.frames_per_batch >= 1, "collector.frames_per_batch", ">= 1", col.frames_per_batch)
    _require(
        col.total_frames >= col.frames_per_batch,
        "collector.total_frames",
        f">= collector.frames_per_batch = {col.frames_per_batch}",
        col.total_frames,
    )
    _require(
        col.init_random_frames >= 0, "collector.init_random_frames", ">= 0", col.init_random_frames
    )
    _require(col.num_workers >= 1, "collector.num_workers", ">= 1", col.num_workers)
    if col.kind == "async":
        _require(
            col.num_workers == 1, "collector.num_workers", "1 for collector=async", col.num_workers
        )
    if col.kind == "ray":
        _require(
            col.frames_per_batch % col.num_workers == 0,
            "collector.frames_per_batch",
            f"a multiple of collector.num_workers = {col.num_workers}",
            col.frames_per_batch,
        )
    ev = cfg.eval
    _require(ev.interval > 0, "eval.interval", "> 0", ev.interval)
    _require(ev.steps >= 1, "eval.steps", ">= 1", ev.steps)
    _require(
        0 <= ev.window_start < ev.steps,
        "eval.window_start",
        f">= 0 and < eval.steps = {ev.steps}",
        ev.window_start,
    )
    _require(
        ev.circling_max_radius_error > 0,
        "eval.circling_max_radius_error",
        "> 0",
        ev.circling_max_radius_error,
    )
    _require(cfg.train.num_threads >= 1, "train.num_threads", ">= 1", cfg.train.num_threads)
    if ev.video:
        _require(ev.video_every >= 1, "eval.video_every", ">= 1", ev.video_every)
        _require(
            cfg.env.name != "maze", "eval.video", "false for a maze (nothing to render)", ev.video
        )
        if os.environ.get("MUJOCO_GL", "") not in ("egl", "osmesa", "glfw"):
            raise ConfigError(
                "eval.video=true needs MUJOCO_GL=osmesa (or egl on a GPU) set before the run "
                f"starts (got MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r})"
            )
    fig = cfg.figures
    _require(
        fig.policy_map_resolution >= 2,
        "figures.policy_map_resolution",
        ">= 2",
        fig.policy_map_resolution,
    )
    _require(fig.extent > 0, "figures.extent", "> 0", fig.extent)
    _require(fig.returns_window >= 1, "figures.returns_window", ">= 1", fig.returns_window)
    ck = cfg.checkpoint
    _require(ck.interval > 0, "checkpoint.interval", "> 0", ck.interval)
    _require(ck.keep >= 1, "checkpoint.keep", ">= 1", ck.keep)


def validate(cfg: DictConfig) -> DictConfig:
    """Check the values a schema cannot; raise :class:`ConfigError` naming the field."""
    _validate_env(cfg.env)
    _validate_reward(cfg.reward)
    _validate_exploration(cfg.exploration)
    _validate_learning(cfg)
    _validate_loop(cfg)
    return cfg


def to_container(cfg: DictConfig) -> dict[str, Any]:
    """The resolved config as plain JSON-compatible data (enums as names)."""
    return OmegaConf.to_container(cfg, resolve=True, enum_to_str=True)


def from_container(data: dict[str, Any]) -> DictConfig:
    """Rebuild a typed config from :func:`to_container` output (e.g. a checkpoint)."""
    cfg = OmegaConf.structured(Config)
    for group, schemas in SCHEMAS.items():
        value = data.get(group, {})
        tag = "name" if group == "env" else "kind"
        schema = schemas.get(value.get(tag)) if len(schemas) > 1 else None
        schema = schema or next(iter(schemas.values()))
        cfg[group] = OmegaConf.merge(OmegaConf.structured(schema), value)
    rest = {key: value for key, value in data.items() if key not in SCHEMAS}
    return OmegaConf.merge(cfg, rest)
