"""Exploration modules appended to the greedy Q-value actor.

``exploration=egreedy_frames`` is torchrl's ``EGreedyModule`` (epsilon linear
in frames). Modules explore only under ``ExplorationType.RANDOM`` (the
collector's default) and act greedily under ``DETERMINISTIC``. Every module
offers ``eps`` (the current random-action probability) and ``step(frames)``
(advance the schedule by that many collected frames).
"""

from __future__ import annotations

from omegaconf import DictConfig
from tensordict.nn import TensorDictModuleBase, TensorDictSequential
from torchrl.modules import EGreedyModule, QValueActor

from circle_agent.agent import action_spec


def make_exploration(cfg: DictConfig) -> TensorDictModuleBase:
    """The configured exploration module (``cfg.exploration``)."""
    exploration = cfg.exploration
    if exploration.kind == "egreedy_frames":
        return EGreedyModule(
            spec=action_spec(cfg.env),
            eps_init=float(exploration.eps_init),
            eps_end=float(exploration.eps_end),
            annealing_num_steps=exploration.annealing_frames,
        )
    raise ValueError(f"exploration.kind: unknown exploration {exploration.kind!r}")


def make_exploration_policy(
    q_network: QValueActor, exploration: TensorDictModuleBase
) -> TensorDictSequential:
    """Greedy actor followed by the exploration module: the collector's policy."""
    return TensorDictSequential(q_network, exploration)
