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
     2b the same on the ``env.num_robots``-robot model, in robot steps/s (the floor
     of rows 4b and 5, ``mujoco_floor_batched_sps``);
  3. TorchRL ``DMControlWrapper`` alone, ``rollout``;
  4. the task's full training env (``make_task(cfg).make_env()``, ``env.num_robots``
     robots), ``rollout``; 4c the same env's base without its transforms
     (``MultiRobotEnv``), so that 2b, 4c and 4b split the env's cost into the
     physics, TorchRL's env step and the transforms;
  5. the training ``Collector`` with a random policy, then with the
     epsilon-greedy DQN policy;
  6. the real training loop (``train``) without evaluations, frames/s, with
     the configured collector (by default ``async``: collection in a worker
     process, overlapping the updates) and with ``collector=sync`` (collection
     in the training process, between the updates);
  7. ms per optimisation step (sample, loss, backward, Adam, target update) on
     one core: the project's (the fused step, ``loss.fast=true``), torchrl's
     ``DQNLoss``/``SoftUpdate`` with one sample per update (``loss.fast=false``,
     the reference) and with ``optim.compile=true`` (compiled before timing),
     beside a plain-PyTorch double-DQN step of the same network and batch and,
     where ``jax`` and ``optax`` are installed (``.[peer]``), the same step jitted
     by JAX with its sampling inside (``bench/jax_update.py``, ``update_jax_ms``),
     in a process of its own that takes its turn in each round; ``update_jax_ratio``
     is the median of the rounds' ratios of the project's step to it. Every step
     samples from a buffer of ``replay_buffer.size`` made-up transitions;
  8. greedy evaluation rollouts through TorchRL and stepped on MuJoCo directly.

Rows 1-5 take turns, one repeat of each per round, so that their ratios to row 1
hold through the speed swings of a shared machine. Then the replay buffer's
memory at capacity and the process's peak RSS.

Usage: ``python -m circle_agent.bench [repeats=N] [steps=N] [train_frames=N] [key=value ...]``.
Example: ``python -m circle_agent.bench env.num_robots=16 repeats=1 steps=500``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

import mujoco
import torch
from hydra.errors import HydraException
from omegaconf import DictConfig
from omegaconf.errors import OmegaConfBaseException
from torchrl.envs import DMControlWrapper

from circle_agent.bench.env_rows import (
    bare_env_rate,
    collector_rate,
    raw_dm_control,
    raw_mujoco,
    raw_mujoco_batched,
    rollout_rate,
)
from circle_agent.bench.loop_rows import compose_default, evaluation_rate, training_rate
from circle_agent.bench.timing import (
    interleaved_ms,
    interleaved_ms_rounds,
    interleaved_rates,
    median_rate,
    median_timed_rate,
    timed,
)
from circle_agent.bench.update_rows import plain_update_step, project_update_step, replay_buffer_mb
from circle_agent.run.build import build_learner
from circle_agent.run.cli import condense
from circle_agent.run.config import ConfigError, validate
from circle_agent.run.help import plain
from circle_agent.run.memory import peak_rss_mb
from circle_agent.run.workarounds import pandas_probe_skipped
from circle_agent.tasks.registry import load_domain, make_task


@contextlib.contextmanager
def one_core() -> Iterator[None]:
    """This process held to the first core it may use inside the block, the core
    ``bench/jax_update.py`` holds itself to (a child inherits the affinity)."""
    if not hasattr(os, "sched_setaffinity"):
        yield
        return
    allowed = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {min(allowed)})
    try:
        yield
    finally:
        os.sched_setaffinity(0, allowed)


@dataclasses.dataclass
class JaxFloor:
    """The served floor: ``repeat()`` has it time about ``steps`` steps and returns its ms
    per step; ``facts`` are its versions and settings; ``process`` is its process."""

    repeat: Callable[[], float]
    facts: dict
    process: subprocess.Popen


@contextlib.contextmanager
def jax_update_floor(overrides: list[str], steps: int) -> Iterator[JaxFloor | None]:
    """Row 7's floor, ``bench/jax_update.py serve=1`` in a process of its own (XLA's
    flags are read at its import), waiting for its turns; ``None`` without jax and
    optax. Its errors go to a file, read if it fails; it ends with the block."""
    command = [sys.executable, "-m", "circle_agent.bench.jax_update", "serve=1",
               f"steps={steps}", *overrides]
    with tempfile.TemporaryFile("w+") as errors:
        server = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                  stderr=errors, text=True)

        def failure() -> str:
            server.wait()
            errors.seek(0)
            return errors.read()[-500:]

        try:
            ready = server.stdout.readline()
            if not ready:
                message = failure()
                if server.returncode != 3:
                    print(f"jax_update failed: {message}", file=sys.stderr)
                yield None
                return

            def repeat() -> float:
                server.stdin.write("time\n")
                server.stdin.flush()
                answer = server.stdout.readline()
                if not answer:
                    raise RuntimeError(f"jax_update stopped: {failure()}")
                return json.loads(answer)["ms"]

            yield JaxFloor(repeat, json.loads(ready), server)
        finally:
            server.stdin.close()  # the end of its input: it returns
            try:
                server.wait(timeout=60)
            except subprocess.TimeoutExpired:
                server.kill()
                server.wait()
            server.stdout.close()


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
    """Parse the options, time every row and print the table; returns the exit code."""
    args = sys.argv[1:] if argv is None else argv
    if {"-h", "--help"} & set(args):
        print(plain(__doc__))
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
    with pandas_probe_skipped():
        return _measure(cfg, overrides, options)


def _measure(cfg: DictConfig, overrides: list[str], options: dict[str, int]) -> int:
    repeats, steps = options["repeats"], options["steps"]
    robots = cfg.env.num_robots
    fleet = f"{robots} robot" + ("" if robots == 1 else "s")

    rows: list[tuple[str, str, float]] = []
    results: dict[str, float] = {}
    extras: dict[str, object] = {}  # facts of the JAX floor (versions, its core)

    def measure(key: str, label: str, unit: str, rate: float) -> None:
        rows.append((label, unit, rate))
        results[key] = rate

    single = compose_default([*overrides, "env.num_robots=1"])
    in_process = compose_default([*overrides, "collector=sync"])
    batches = max(4000 // cfg.collector.frames_per_batch, 10)
    task = make_task(cfg)
    policy = build_learner(cfg, task).policy
    wrapper = DMControlWrapper(load_domain("turtlebot", max_steps=None))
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
        "mujoco_floor_batched_sps": (
            f"2b raw mj_step, {fleet}",
            "frames/s",
            timed(raw_mujoco_batched(cfg, max(steps // robots, 50))),
        ),
        "dmcontrol_wrapper_sps": (
            "3 DMControlWrapper rollout",
            "steps/s",
            timed(rollout_rate(wrapper, steps)),
        ),
        "make_env_single_fps": (
            "4a make_env, 1 robot, rollout",
            "frames/s",
            timed(rollout_rate(make_task(single).make_env(), steps)),
        ),
        "make_env_fps": (
            f"4b make_env, {fleet}, rollout",
            "frames/s",
            timed(rollout_rate(task.make_env(), max(steps // robots, 50))),
        ),
        "bare_env_fps": (
            f"4c the same env, no transforms, {fleet}",
            "frames/s",
            timed(bare_env_rate(cfg, max(steps // robots, 50))),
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
    # One thread on one core, as the JAX floor runs; the floor takes its turn in each
    # round, so that each round's ratio is of two timings a second apart.
    with one_core(), jax_update_floor(overrides, calls * per_batch) as floor:
        elsewhere = {} if floor is None else {"update_jax_ms": floor.repeat}
        rounds = interleaved_ms_rounds(updates, max(repeats, 9), elsewhere)
    results.update({name: statistics.median(values) for name, values in rounds.items()})
    if floor is not None:
        extras.update(floor.facts)
        results["update_jax_ratio"] = statistics.median(
            ours / floor_ms
            for ours, floor_ms in zip(rounds["update_ms"], rounds["update_jax_ms"], strict=True)
        )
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
    results["peak_rss_mb"] = peak_rss_mb()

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
    if "update_jax_ms" in results:
        jax_ms = results["update_jax_ms"]
        print(
            f"{'7 update step (JAX jit, the floor)':<40} {jax_ms:>12.2f}  {'ms':<9}"
            f" project {results['update_jax_ratio']:.2f}x (median of the rounds' ratios)"
        )
    else:
        print("7 update step (JAX jit): not measured (pip install -e .[peer])")
    print(
        f"replay buffer at {cfg.replay_buffer.size:,} transitions: "
        f"{results['replay_buffer_mb']:.1f} MB; this process peaked at "
        f"{results['peak_rss_mb']:,.0f} MB resident"
    )
    print(json.dumps({**{k: round(v, 3) for k, v in results.items()}, **facts, **extras}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
