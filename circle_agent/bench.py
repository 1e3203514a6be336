"""Throughput benchmark: ``python -m circle_agent.bench [key=value ...]``.

Measures, in one process, the pipeline from raw physics to the training loop
and prints one table (steps or frames per second, and the ratio to row 1)
followed by one JSON line. Every number is the median of ``repeats`` runs.
Overrides are config keys (e.g. ``env.num_robots=32``) applied to the default
config, plus ``repeats=N``, ``steps=N`` (row 1-4 length) and
``train_frames=N`` (row 6 length).

Rows:
  1. raw dm_control: ``turtlebot.load()``, ``env.step`` in a Python loop;
  2. raw MuJoCo: ``mujoco.mj_step`` for the same physics substeps (the floor);
  3. TorchRL ``DMControlWrapper`` alone, ``rollout``;
  4. the full env of ``make_env(cfg)`` (``env.num_robots`` robots), ``rollout``;
  5. the training ``Collector`` with a random policy, then with the
     epsilon-greedy DQN policy;
  6. the real training loop (``train``) without evaluations, frames/s, with
     the configured collector (by default ``async``: collection in a worker
     process, overlapping the updates) and with ``collector=sync`` (collection
     in the training process, between the updates);
  7. ms per optimisation step (sample, loss, backward, Adam, target update),
     eager, as torchrl's ``DQNLoss``/``SoftUpdate`` with one sample per update
     (``loss.fast=false``, the reference) and with ``optim.compile=true``
     (compiled before timing), beside a plain-PyTorch double-DQN step of the
     same network and batch;
  8. greedy evaluation rollouts through TorchRL and stepped on MuJoCo directly.

Rows 1-5 take turns, one repeat of each per round, so that their ratios to row 1
hold through the speed swings of a shared machine. Then the replay buffer's
memory at capacity and the process's peak RSS.
"""

from __future__ import annotations

import copy
import itertools
import json
import os
import platform
import resource
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np
import torch
from hydra import compose, initialize_config_dir
from hydra.errors import HydraException
from omegaconf import DictConfig
from omegaconf.errors import OmegaConfBaseException
from tensordict import TensorDict
from torchrl.envs import DMControlWrapper

from circle_agent.agent import make_agent, make_constant_q_network
from circle_agent.cli import condense
from circle_agent.collector import make_collector
from circle_agent.config import CONF_DIR, ConfigError, validate
from circle_agent.envs import make_env, turtlebot
from circle_agent.envs.factory import observation_size
from circle_agent.envs.transforms import omega_grid
from circle_agent.evaluate import Evaluator
from circle_agent.exploration import make_exploration, make_exploration_policy
from circle_agent.replay_buffer import make_replay_buffer, replay_batches
from circle_agent.train import train


def median_rate(run: Callable[[], int], repeats: int) -> float:
    """Median of ``count / seconds`` over ``repeats`` calls of ``run`` (returns the count)."""
    return median_timed_rate(timed(run), repeats)


def timed(run: Callable[[], int]) -> Callable[[], tuple[int, float]]:
    """``run`` (which returns a count) as one that returns ``(count, seconds)``."""

    def timed_run() -> tuple[int, float]:
        start = time.perf_counter()
        count = run()
        return count, time.perf_counter() - start

    return timed_run


def interleaved_rates(
    runs: dict[str, Callable[[], tuple[int, float]]], repeats: int
) -> dict[str, float]:
    """Median ``count / seconds`` of each run, the runs taking turns (one repeat
    of each, then the next round) as in :func:`interleaved_ms`: their ratios to
    row 1 then hold through a slow patch of the machine."""
    rates: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(repeats):
        for name, run in runs.items():
            count, seconds = run()
            rates[name].append(count / seconds)
    return {name: statistics.median(values) for name, values in rates.items()}


def median_timed_rate(run: Callable[[], tuple[int, float]], repeats: int) -> float:
    """Median rate where ``run`` times itself and returns ``(count, seconds)``."""
    return interleaved_rates({"run": run}, repeats)["run"]


def raw_dm_control(cfg: DictConfig, steps: int) -> Callable[[], int]:
    env = turtlebot.load(max_steps=None, physics_timestep=cfg.env.physics_timestep)
    env.reset()
    action = np.array([0.1])

    def run() -> int:
        for _ in range(steps):
            env.step(action)
        return steps

    return run


def raw_mujoco(cfg: DictConfig, steps: int) -> Callable[[], int]:
    """Control steps per second if the physics were all there is."""
    env = turtlebot.load(max_steps=None, physics_timestep=cfg.env.physics_timestep)
    env.reset()
    model, data = env.physics.model.ptr, env.physics.data.ptr
    substeps = round(cfg.env.control_timestep / cfg.env.physics_timestep)

    def run() -> int:
        for _ in range(steps):
            mujoco.mj_step(model, data, substeps)
        return steps

    return run


def rollout_rate(env, steps: int) -> Callable[[], int]:
    env.rollout(10, break_when_any_done=False)

    def run() -> int:
        data = env.rollout(steps, break_when_any_done=False)
        return data.numel()

    return run


def collector_rate(cfg: DictConfig, policy, batches: int) -> Callable[[], tuple[int, float]]:
    """Frames and seconds of iterating a fresh collector of a ``collector=sync``
    config, built as training builds it (construction not timed); ``policy``
    acts from the first frame (no random warm-up), ``None``: uniform random actions."""
    cfg = cfg.copy()
    cfg.collector.init_random_frames = 0

    def run() -> tuple[int, float]:
        total = cfg.collector.frames_per_batch * batches
        collector = make_collector(cfg, policy, total_frames=total)
        start = time.perf_counter()
        frames = sum(data.numel() for data in collector)
        elapsed = time.perf_counter() - start
        collector.shutdown()
        return frames, elapsed

    return run


def plain_update_step(cfg: DictConfig) -> Callable[[], int]:
    """The same double-DQN math in plain PyTorch: the floor for this CPU."""
    sizes = [observation_size(cfg.env), *cfg.network.num_cells, cfg.env.n_actions]
    layers: list[torch.nn.Module] = []
    for fan_in, fan_out in itertools.pairwise(sizes):
        layers += [torch.nn.Linear(fan_in, fan_out), torch.nn.ReLU()]
    online = torch.nn.Sequential(*layers[:-1])
    target = copy.deepcopy(online)
    optimizer = torch.optim.Adam(online.parameters(), lr=cfg.optim.lr)
    size, batch = 50_000, cfg.replay_buffer.batch_size
    obs = torch.randn(size, sizes[0])
    next_obs = torch.randn(size, sizes[0])
    action = torch.randint(sizes[-1], (size,))
    reward = torch.rand(size)
    terminal = torch.zeros(size, dtype=torch.bool)
    gamma, tau = cfg.loss.gamma, cfg.loss.tau

    def step() -> None:
        index = torch.randint(size, (batch,))
        q = online(obs[index]).gather(1, action[index, None]).squeeze(1)
        with torch.no_grad():
            best = online(next_obs[index]).argmax(1, keepdim=True)
            next_q = target(next_obs[index]).gather(1, best).squeeze(1)
            y = reward[index] + gamma * (~terminal[index]) * next_q
        loss = (q - y).pow(2).mean()
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(online.parameters(), cfg.optim.max_grad_norm or 1e9)
        optimizer.step()
        with torch.no_grad():
            for p, p_target in zip(online.parameters(), target.parameters(), strict=True):
                p_target.lerp_(p, tau)

    return step


def project_update_step(cfg: DictConfig, reference: bool = False) -> Callable[[], None]:
    """The training loop's updates of one collected batch: ``optim.updates_per_batch``
    replay samples and ``Agent.update`` calls (time it, then divide by that count).

    ``reference``: torchrl's ``DQNLoss`` and ``SoftUpdate`` as they are
    (``loss.fast=false``) and one ``buffer.sample()`` per update, as before the
    fast path existed.
    """
    cfg = cfg.copy()
    cfg.loss.fast = cfg.loss.fast and not reference
    agent = make_agent(cfg)
    buffer = make_replay_buffer(cfg.replay_buffer)
    buffer.extend(random_transitions(50_000, observation_size(cfg.env), cfg.env.n_actions))
    count = cfg.optim.updates_per_batch

    def step() -> None:
        if reference:
            for _ in range(count):
                agent.update(buffer.sample())
        else:
            for batch in replay_batches(buffer, count):
                agent.update(batch)

    return step


def random_transitions(size: int, dim: int, n_actions: int) -> TensorDict:
    """``size`` made-up transitions with the keys the replay buffer stores."""
    return TensorDict(
        {
            "observation": torch.randn(size, dim),
            "action": torch.randint(n_actions, (size,)),
            "next": {
                "observation": torch.randn(size, dim),
                "reward": torch.rand(size, 1),
                "done": torch.zeros(size, 1, dtype=torch.bool),
                "terminated": torch.zeros(size, 1, dtype=torch.bool),
            },
        },
        batch_size=[size],
    )


def evaluation_rate(cfg: DictConfig, rollout: str) -> Callable[[], int]:
    """Steps per second of greedy evaluations (``eval.rollout``), a circling policy."""
    eval_cfg = cfg.copy()
    eval_cfg.eval.rollout = rollout
    evaluator = Evaluator(eval_cfg)
    grid = omega_grid(cfg.env.omega_min, cfg.env.omega_max, cfg.env.n_actions)
    # Always the omega closest to 0.1 rad/s: the robot circles, never leaves the arena.
    network = make_constant_q_network(eval_cfg, int((grid - 0.1).abs().argmin()))

    def run() -> int:
        return len(evaluator(network).trajectory) - 1

    return run


def replay_buffer_mb(cfg: DictConfig) -> float:
    """Memory of the replay buffer's storage at its capacity (``replay_buffer.size``)."""
    buffer = make_replay_buffer(cfg.replay_buffer)
    buffer.extend(random_transitions(1, observation_size(cfg.env), cfg.env.n_actions))
    return buffer.storage._storage.bytes() / 2**20


def interleaved_ms(
    steps: dict[str, tuple[Callable[[], None], int, int]], repeats: int
) -> dict[str, float]:
    """Median ms per unit of work of each ``name: (step, calls, units per call)``.

    The steps take turns (one repeat of each, then the next round), so that a
    slow patch of this shared machine slows all of them alike and their
    ratios hold.
    """
    for step, _, per_call in steps.values():
        for _ in range(max(20 // per_call, 2)):
            step()
    times: dict[str, list[float]] = {name: [] for name in steps}
    for _ in range(repeats):
        for name, (step, calls, per_call) in steps.items():
            start = time.perf_counter()
            for _ in range(calls):
                step()
            times[name].append(1000.0 * (time.perf_counter() - start) / (calls * per_call))
    return {name: statistics.median(values) for name, values in times.items()}


def training_rate(cfg: DictConfig, frames: int) -> Callable[[], tuple[int, float]]:
    """Frames and seconds of the training loop (the run's start-up not counted)."""
    run_cfg = cfg.copy()
    run_cfg.collector.total_frames = frames
    run_cfg.eval.interval = frames * 10  # only the final evaluation
    run_cfg.eval.steps = 1 + run_cfg.eval.window_start
    run_cfg.logger = compose_default(["logger=none"]).logger
    run_cfg.train.progress_bar = False

    def run() -> tuple[int, float]:
        with tempfile.TemporaryDirectory() as run_dir:
            summary = train(run_cfg, Path(run_dir))
        return summary["frames"], summary["wall_time_s"] - summary["startup_s"]

    return run


def compose_default(overrides: list[str]) -> DictConfig:
    with initialize_config_dir(str(CONF_DIR), version_base=None):
        return compose("config", overrides=overrides)


def machine_facts() -> dict[str, object]:
    cpu = platform.processor() or platform.machine()
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    import tensordict
    import torchrl

    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "torch": torch.__version__,
        "torchrl": torchrl.__version__,
        "tensordict": tensordict.__version__,
        "mujoco": mujoco.__version__,
        "torch_threads": torch.get_num_threads(),
    }


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if {"-h", "--help"} & set(args):
        print(__doc__)
        return 0
    options = {"repeats": 3, "steps": 2000, "train_frames": 20_480}
    overrides = []
    try:
        for arg in args:
            key, _, value = arg.partition("=")
            if key in options and not (value.isdigit() and int(value) >= 1):
                raise ValueError(f"{key}: expected a whole number >= 1, got {value!r}")
            if key in options:
                options[key] = int(value)
            else:
                overrides.append(arg)
        cfg = validate(compose_default(overrides))
    except (HydraException, OmegaConfBaseException, ConfigError, ValueError) as error:
        print(f"error: {condense(str(error))}", file=sys.stderr)
        return 2
    torch.set_num_threads(cfg.train.num_threads)
    repeats, steps = options["repeats"], options["steps"]
    robots = cfg.env.num_robots

    rows: list[tuple[str, str, float]] = []
    results: dict[str, float] = {}

    def measure(key: str, label: str, unit: str, rate: float) -> None:
        rows.append((label, unit, rate))
        results[key] = rate

    single = compose_default([*overrides, "env.num_robots=1"])
    in_process = compose_default([*overrides, "collector=sync"])
    batches = max(4000 // cfg.collector.frames_per_batch, 10)
    agent = make_agent(cfg)
    policy = make_exploration_policy(agent.q_network, make_exploration(cfg))
    wrapper = DMControlWrapper(turtlebot.load(max_steps=None))
    pipeline = {
        "raw_dm_control_sps": (
            "1 raw dm_control env.step loop",
            "steps/s",
            timed(raw_dm_control(cfg, steps)),
        ),
        "mujoco_floor_sps": (
            "2 raw mj_step, same substeps",
            "steps/s",
            timed(raw_mujoco(cfg, steps)),
        ),
        "dmcontrol_wrapper_sps": (
            "3 DMControlWrapper rollout",
            "steps/s",
            timed(rollout_rate(wrapper, steps)),
        ),
        "make_env_single_fps": (
            "4a make_env, 1 robot, rollout",
            "frames/s",
            timed(rollout_rate(make_env(single), steps)),
        ),
        "make_env_fps": (
            f"4b make_env, {robots} robots, rollout",
            "frames/s",
            timed(rollout_rate(make_env(cfg), max(steps // robots, 50))),
        ),
        "collector_random_fps": (
            "5a Collector, random policy",
            "frames/s",
            collector_rate(in_process, None, batches),
        ),
        "collector_policy_fps": (
            "5b Collector, epsilon-greedy DQN",
            "frames/s",
            collector_rate(in_process, policy, batches),
        ),
    }
    rates = interleaved_rates({key: run for key, (_, _, run) in pipeline.items()}, repeats)
    for key, (label, unit, _) in pipeline.items():
        measure(key, label, unit, rates[key])
    # Row 7 before the training rows and the compiled update last: a process that
    # has run torch.compile or a worker process times eager updates less evenly.
    per_batch = cfg.optim.updates_per_batch
    calls = max(200 // per_batch, 5)
    updates = {
        "update_ms": (project_update_step(cfg), calls, per_batch),
        "update_reference_ms": (project_update_step(cfg, reference=True), calls, per_batch),
        "plain_update_ms": (plain_update_step(cfg), calls * per_batch, 1),
    }
    results.update(interleaved_ms(updates, max(repeats, 5)))
    plain_ms = results["plain_update_ms"]
    measure(
        "train_fps",
        "6a training loop (no evaluation)",
        "frames/s",
        median_timed_rate(training_rate(cfg, options["train_frames"]), repeats),
    )
    measure(
        "train_sync_fps",
        "6b the same, collector=sync",
        "frames/s",
        median_timed_rate(training_rate(in_process, options["train_frames"]), repeats),
    )
    measure(
        "eval_torchrl_sps",
        "8a evaluation, eval.rollout=torchrl",
        "steps/s",
        median_rate(evaluation_rate(cfg, "torchrl"), repeats),
    )
    measure(
        "eval_mujoco_sps",
        "8b evaluation, eval.rollout=mujoco",
        "steps/s",
        median_rate(evaluation_rate(cfg, "mujoco"), repeats),
    )
    compiled = cfg.copy()
    compiled.optim.compile = True
    compiled_step = (project_update_step(compiled), calls, per_batch)
    results.update(interleaved_ms({"update_compiled_ms": compiled_step}, repeats))
    results["replay_buffer_mb"] = replay_buffer_mb(cfg)
    results["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024

    facts = machine_facts()
    print("machine: " + ", ".join(f"{key} {value}" for key, value in facts.items()))
    print(
        f"config: env.num_robots={robots}, collector.frames_per_batch="
        f"{cfg.collector.frames_per_batch}, optim.updates_per_batch="
        f"{cfg.optim.updates_per_batch}, replay_buffer.batch_size="
        f"{cfg.replay_buffer.batch_size}; medians of {repeats} repeats"
    )
    base = rows[0][2]
    print(f"{'row':<40} {'rate':>12}  {'unit':<9} {'x row 1':>8}")
    for label, unit, rate in rows:
        print(f"{label:<40} {rate:>12,.0f}  {unit:<9} {rate / base:>8.2f}")
    update_rows = {
        "update_ms": "7 update step (project)",
        "update_reference_ms": "7 update step (torchrl reference)",
        "update_compiled_ms": "7 update step (optim.compile=true)",
    }
    for key, label in update_rows.items():
        print(
            f"{label:<40} {results[key]:>12.2f}  {'ms':<9} {results[key] / plain_ms:>7.2f}x plain"
        )
    print(f"{'7 update step (plain PyTorch)':<40} {plain_ms:>12.2f}  {'ms':<9}")
    print(
        f"replay buffer at {cfg.replay_buffer.size:,} transitions: "
        f"{results['replay_buffer_mb']:.1f} MB; this process peaked at "
        f"{results['peak_rss_mb']:,.0f} MB resident"
    )
    print(json.dumps({**{k: round(v, 3) for k, v in results.items()}, **facts}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
