"""The fair peers: SB3 and SBX DQN trained on this task with the project's settings.

``python -m circle_agent.bench.peer_sb3 [seed=N] [key=value ...]`` (Stable-Baselines3, torch)
and ``python -m circle_agent.bench.peer_sbx ...`` (SBX, its JAX sibling), from the optional
extra ``pip install -e .[peer]``. Each trains its DQN through the project's Gymnasium face
(``tasks/turtlebot/gym_env.py``) with the project's default task settings and
hyperparameters, and is evaluated with the project's own greedy rollout and circling metric:

* 32 envs (``DummyVecEnv``), 500-step episodes from random starts within 6 m
  with random headings, the heading in the observation, the default's reward
  (all from the default config);
* gamma 0.97, ``loss.n_steps``-step returns (the libraries' ``NStepReplayBuffer``),
  Adam at ``optim.lr`` (with ``optim.lr_end``, SB3 follows the project's linear
  schedule over the budget; SBX's DQN keeps its first learning rate), batch 256,
  a [100, 100] ReLU network, 100k transitions, 1,024 random frames first,
  gradient clipping at 10 (SB3; SBX's DQN does not clip);
* one update per 8 frames: 4 gradient steps per step of the 32 envs;
* soft target updates: the libraries update their target once per env step, i.e.
  every 4 gradient steps, so their ``tau`` is ``1 - (1 - 0.02) ** 4``, what 4
  updates of ``tau = 0.02`` mix in;
* epsilon 1 -> 0.05 over the first 50k frames;
* a greedy evaluation (``eval.rollout=mujoco``, from the origin) every 5,000
  frames; training stops at the first circling evaluation.

What differs and cannot be set in their DQN: the loss is the Huber loss (the
project's is the squared error), it is not double DQN, the MLP has no LayerNorm
(``network.layer_norm``) and the policy is the online network, not a moving
average of it (``optim.ema``). Prints one JSON line: the library, the seed,
frames and seconds to the first circling (the process's age then, imports
included; ``null`` if it never circled), the frames and the process's age at its
first step of the envs (``first_frames``, ``first_wall_s``) and the evaluations.
Exit code 2 for a bad command line, 3 when the library is missing.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable

import torch
from omegaconf import DictConfig

from circle_agent.bench.loop_rows import compose_default
from circle_agent.dqn.agent import scheduled_lr
from circle_agent.run.process_clock import process_age_s
from circle_agent.tasks.registry import make_task

UPDATES_PER_STEP = 4  # 32 frames per env step, one update per 8 frames


def _sb3():
    from stable_baselines3 import DQN

    def q_values(model) -> Callable[[torch.Tensor], torch.Tensor]:
        return lambda obs: model.q_net(obs.float()[None])[0]

    return DQN, True, q_values


def _sbx():
    import numpy as np
    from sbx import DQN

    def q_values(model) -> Callable[[torch.Tensor], torch.Tensor]:
        policy = model.policy

        def values(obs: torch.Tensor) -> torch.Tensor:
            q = policy.qf.apply(policy.qf_state.params, obs.numpy()[None].astype(np.float32))
            return torch.from_numpy(np.array(q[0]))

        return values

    return DQN, False, q_values


def learning_rate(optim: DictConfig, total: int) -> float | Callable[[float], float]:
    """``optim.lr``, or with ``optim.lr_end`` the project's schedule (:func:`scheduled_lr`) as
    SB3 asks for it: a function of the progress remaining, 1 at the start, 0 at ``total``."""
    if optim.lr_end is None:
        return float(optim.lr)
    return lambda remaining: scheduled_lr(optim, round((1 - remaining) * total), total)


LIBRARIES = {"sb3": ("stable-baselines3", _sb3), "sbx": ("sbx-rl", _sbx)}


def main(library: str, argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    package, load = LIBRARIES[library]
    try:
        dqn_class, clips, q_values = load()
        from stable_baselines3.common.callbacks import BaseCallback
        from stable_baselines3.common.vec_env import DummyVecEnv
    except ImportError:
        print(f"error: {package} is not installed (pip install -e .[peer])", file=sys.stderr)
        return 3
    try:
        cfg = compose_default(args)
    except Exception as error:  # Hydra's override errors
        print(f"error: {error}", file=sys.stderr)
        return 2
    torch.set_num_threads(cfg.train.num_threads)
    task = make_task(cfg)
    ev = cfg.eval
    envs = DummyVecEnv([task.make_gym_env] * task.num_envs)
    envs.seed(cfg.seed)
    total = cfg.collector.total_frames
    extra = {"max_grad_norm": cfg.optim.max_grad_norm} if clips else {}
    model = dqn_class(
        "MlpPolicy",
        envs,
        learning_rate=learning_rate(cfg.optim, total),
        buffer_size=cfg.replay_buffer.size,
        learning_starts=cfg.collector.init_random_frames,
        batch_size=cfg.replay_buffer.batch_size,
        tau=1 - (1 - cfg.loss.tau) ** UPDATES_PER_STEP,
        gamma=cfg.loss.gamma,
        n_steps=cfg.loss.n_steps,
        train_freq=1,
        gradient_steps=UPDATES_PER_STEP,
        target_update_interval=1,
        exploration_fraction=cfg.exploration.annealing_frames / total,
        exploration_initial_eps=cfg.exploration.eps_init,
        exploration_final_eps=cfg.exploration.eps_end,
        policy_kwargs=dict(net_arch=list(cfg.network.num_cells)),
        seed=cfg.seed,
        device="cpu",
        **extra,
    )
    evaluator = task.make_evaluator()
    values = q_values(model)
    result = {"library": library, "seed": cfg.seed, "frames": None, "wall_s": None,
              "first_frames": None, "first_wall_s": None, "evaluations": []}

    class Evaluate(BaseCallback):
        """A greedy evaluation every ``eval.interval`` frames; False stops at circling."""

        next_eval = ev.interval

        def _on_step(self) -> bool:
            if result["first_frames"] is None:  # the envs' first step is done
                result["first_frames"] = self.num_timesteps
                result["first_wall_s"] = round(process_age_s(), 2)
            if self.num_timesteps < self.next_eval:
                return True
            self.next_eval += ev.interval
            with torch.no_grad():
                evaluation = evaluator(None, values)
            result["evaluations"].append([self.num_timesteps, evaluation.metrics.label()])
            if evaluation.success:
                result["frames"] = self.num_timesteps
                result["wall_s"] = round(process_age_s(), 2)
                return False
            return True

    model.learn(total_timesteps=total, callback=Evaluate())
    print(json.dumps(result))
    return 0
