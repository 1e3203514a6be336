"""The fair peer: SB3 DQN on this task, ``python -m circle_agent.bench.peer_sb3 [seed=N]``.

Stable-Baselines3 (the optional extra ``pip install -e .[peer]``) trains its DQN
through the project's Gymnasium face (``tasks/turtlebot/gym_env.py``) with the
project's default task settings and hyperparameters, and is evaluated with the
project's own greedy rollout and circling metric:

* 32 envs (``DummyVecEnv``), 500-step episodes from random starts within 6 m
  with random headings, the heading in the observation, the tangential reward
  (all from the default config);
* gamma 0.97, ``loss.n_steps``-step returns (SB3's ``NStepReplayBuffer``),
  Adam lr 5e-3, batch 256, a [100, 100] ReLU network, 100k transitions, 1,024
  random frames first, gradient clipping at 10;
* one update per 8 frames: 4 gradient steps per step of the 32 envs;
* soft target updates: SB3 updates its target once per env step, i.e. every
  4 gradient steps, so its ``tau`` is ``1 - (1 - 0.02) ** 4``, what 4
  updates of ``tau = 0.02`` mix in;
* epsilon 1 -> 0.05 over the first 50k frames;
* a greedy evaluation (``eval.rollout=mujoco``, from the origin) every 5,000
  frames; training stops at the first circling evaluation.

What differs and cannot be set in SB3's DQN: its loss is the Huber loss (the
project's is the squared error) and it is not double DQN. Prints one JSON
line: the seed, frames and wall seconds to the first circling (from this
module's start; ``null`` if it never circled) and the evaluations.
"""

from __future__ import annotations

import time

STARTED = time.perf_counter()

import json  # noqa: E402
import sys  # noqa: E402

import torch  # noqa: E402

from circle_agent.bench.loop_rows import compose_default  # noqa: E402
from circle_agent.tasks.registry import make_task  # noqa: E402

UPDATES_PER_STEP = 4  # 32 frames per env step, one update per 8 frames


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    try:
        from stable_baselines3 import DQN
        from stable_baselines3.common.callbacks import BaseCallback
        from stable_baselines3.common.vec_env import DummyVecEnv
    except ImportError:
        print("error: stable-baselines3 is not installed (pip install -e .[peer])", file=sys.stderr)
        return 2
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
    model = DQN(
        "MlpPolicy",
        envs,
        learning_rate=cfg.optim.lr,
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
        max_grad_norm=cfg.optim.max_grad_norm,
        policy_kwargs=dict(net_arch=list(cfg.network.num_cells)),
        seed=cfg.seed,
        device="cpu",
    )
    evaluator = task.make_evaluator()
    result = {"seed": cfg.seed, "frames": None, "wall_s": None, "evaluations": []}

    class Evaluate(BaseCallback):
        """A greedy evaluation every ``eval.interval`` frames; False stops at circling."""

        next_eval = ev.interval

        def _on_step(self) -> bool:
            if self.num_timesteps < self.next_eval:
                return True
            self.next_eval += ev.interval
            with torch.no_grad():
                evaluation = evaluator(None, lambda obs: model.q_net(obs.float()[None])[0])
            result["evaluations"].append([self.num_timesteps, evaluation.metrics.label()])
            if evaluation.success:
                result["frames"] = self.num_timesteps
                result["wall_s"] = round(time.perf_counter() - STARTED, 2)
                return False
            return True

    model.learn(total_timesteps=total, callback=Evaluate())
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
