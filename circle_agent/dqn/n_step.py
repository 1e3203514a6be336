"""n-step returns (``loss.n_steps``): collector batches to n-step transitions.

A thin holder of torchrl's ``MultiStepTransform``, used outside a replay
buffer because the project's buffers store flat transitions while the
transform needs each robot's steps in time order (``[rows, T]``). It keeps the
last ``n`` steps of every row from one batch to the next, so returns span the
batches' boundaries; a batch's last ``n`` steps come out with the next batch. The
window is not checkpointed: a resumed run's collector starts new episodes, and the
window with them.

Why not the transform as it comes: it leaves every done key of a transition
as it was at ``t`` and moves only the other ``next`` entries to ``t + k``, so
an episode that terminates within the window would be bootstrapped from its
terminal observation. Here only ``done`` marks the windows' ends, and
``terminated`` (and ``truncated``) are moved with the observation: the target
bootstraps from ``next_observation`` unless the episode terminated there.
``steps_to_next_obs`` (``k + 1``) is what the loss discounts the bootstrap by
(``gamma ** k+1``, as torchrl's TD(0) estimator reads it).
"""

from __future__ import annotations

from omegaconf import DictConfig
from tensordict import TensorDictBase

STEPS_KEY = "steps_to_next_obs"
"""How many steps the stored reward sums before its bootstrap observation."""


class NStepTransitions:
    """``n``-step transitions of collector batches, one robot's steps in order per row."""

    def __init__(self, n_steps: int, gamma: float):
        from torchrl.envs.transforms import MultiStepTransform

        self._transform = MultiStepTransform(n_steps, gamma, done_keys=["done"])

    def __call__(self, data: TensorDictBase) -> TensorDictBase | None:
        """The transitions of ``data`` (``[rows, T]``) whose windows are complete, with the
        reward summed over them and the ``next`` entries of the window's last step;
        ``None`` while fewer than ``n + 1`` steps per row have come in."""
        out = self._transform.inv(data)
        if out is None:
            return None
        # MultiStepTransform keeps the one-step reward and its own discount beside the sum.
        return out.exclude(("next", "original_reward"), "gamma", "nonterminal")


def make_n_step(loss: DictConfig, replay_buffer: DictConfig) -> NStepTransitions | None:
    """What turns collector batches into ``loss.n_steps``-step transitions, or ``None``
    for one-step returns.

    It follows each robot's steps from batch to batch: every collector keeps the same
    robots in the same rows. The hindsight buffer (``replay_buffer=her``) stores
    one-step transitions and forms n-step ones after relabelling, so it takes none.
    """
    if loss.n_steps == 1 or replay_buffer.kind == "her":
        return None
    return NStepTransitions(loss.n_steps, loss.gamma)
