"""``MazeEnv``: a maze layout as a batched TorchRL environment.

Observation: the one-hot state (``observation``, float, length ``n_states``);
action: ``Categorical(n_actions)``; reward 1 and ``terminated`` when a move
reaches a target. A blocked move (a wall or a barrier) leaves the walker in
place with reward 0. Transitions are lookup tables, so any batch size steps
at once.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Categorical, Composite, OneHot, Unbounded
from torchrl.envs import EnvBase

from circle_agent.tasks.maze.layouts import MazeLayout


class MazeEnv(EnvBase):
    """Walkers in ``layout``; each starts at the layout's start (or a random free cell)."""

    def __init__(self, layout: MazeLayout, batch_size: int = 1, random_start: bool = False):
        super().__init__(batch_size=torch.Size([batch_size]), device="cpu")
        self.layout = layout
        self.random_start = random_start
        n_states, n_actions = layout.n_states, len(layout.actions)
        next_state = torch.arange(n_states).unsqueeze(1).repeat(1, n_actions)
        reward = torch.zeros(n_states, n_actions)
        reached = torch.zeros(n_states, n_actions, dtype=torch.bool)
        for state in range(n_states):
            for action in range(n_actions):
                result = layout.move(state, action)
                if result is not None:
                    next_state[state, action], reward[state, action], reached[state, action] = (
                        result
                    )
        self._next_state, self._reward, self._reached = next_state, reward, reached
        self._starts = torch.tensor(layout.walkable_states())
        self._state = torch.full((batch_size,), layout.state(layout.start))
        self._generator = torch.Generator().manual_seed(0)
        shape = self.batch_size
        self.observation_spec = Composite(
            observation=OneHot(n_states, shape=(*shape, n_states), dtype=torch.float32),
            state=Categorical(n_states, shape=shape),
            shape=shape,
        )
        self.action_spec = Categorical(n_actions, shape=shape)
        self.reward_spec = Unbounded((*shape, 1))
        self.done_spec = Composite(
            {
                key: Categorical(2, (*shape, 1), dtype=torch.bool)
                for key in ("done", "terminated", "truncated")
            },
            shape=shape,
        )

    def _observation(self) -> TensorDict:
        one_hot = torch.nn.functional.one_hot(self._state, self.layout.n_states).float()
        return TensorDict(
            {"observation": one_hot, "state": self._state.clone()},
            self.batch_size,
            device=self.device,
        )

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        mask = None if tensordict is None else tensordict.get("_reset", None)
        mask = torch.ones(self.batch_size, dtype=torch.bool) if mask is None else mask.reshape(-1)
        if self.random_start:
            pick = torch.randint(len(self._starts), self.batch_size, generator=self._generator)
            starts = self._starts[pick]
        else:
            starts = torch.full(self.batch_size, self.layout.state(self.layout.start))
        self._state = torch.where(mask, starts, self._state)
        out = self._observation()
        false = torch.zeros((*self.batch_size, 1), dtype=torch.bool)
        out.update({"done": false, "terminated": false.clone(), "truncated": false.clone()})
        return out

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action").long().reshape(self.batch_size)
        reward = self._reward[self._state, action].unsqueeze(-1)
        reached = self._reached[self._state, action].unsqueeze(-1)
        self._state = self._next_state[self._state, action]
        out = self._observation()
        out.update(
            {
                "reward": reward,
                "done": reached,
                "terminated": reached.clone(),
                "truncated": torch.zeros_like(reached),
            }
        )
        return out

    def _set_seed(self, seed: int | None) -> None:
        self._generator.manual_seed(0 if seed is None else seed)
