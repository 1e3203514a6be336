"""Hindsight experience replay for batched multi-robot data, relabelled at sample time.

Why not torchrl's ``HERReplayBuffer`` (torchrl 0.14.1) as it is. It assumes a
1-D storage in which each episode's transitions are contiguous: episode ends
are the rows where ``("next", "done")`` (or ``terminated``) is set, an episode
runs from the row after the previous end to its own end, and a full buffer
adds the write cursor as one more end. A relabelled row takes the stored
``achieved_goal`` of a row drawn from that run (future: from itself to the
end; final: the end; episode: anywhere in it; random: any row of the whole
buffer), writes it into ``desired_goal`` (and ``("next", "desired_goal")``) and
asks ``reward_fn(td)`` for the reward; the first ``int(B * her_ratio)`` rows
of each batch are the relabelled ones. It recomputes no observation, so a
policy must read the goal as a separate key, while this project's goal frame
(position about the commanded centre, scaled by R) has to be recomputed. The
achieved goal it uses is the one stored at the drawn row: store there the
goal that row's step reached, or ``final`` hands out the one before the last step.

Flattened as the replay buffer flattens the collector's ``[N, T]`` data, a
robot's segment that ends without ``done`` runs on into the next robot's, so
torchrl's transform hands out goals of other robots; one torchrl buffer per robot
keeps the robots apart but, once it has wrapped, gives episodes that go on at slot 0
goals of the episode before them, and needs N draws per batch
(``tests/test_her.py::test_torchrl_her_*``; the shares in BENCHMARKS.md,
"Timings the code's docstrings quoted").

So this module keeps torchrl's ``LazyTensorStorage``, ``RandomSampler`` and
``TensorDictReplayBuffer`` for storing and drawing, and adds the part that
knows robots: each collector batch ``[N, T]`` is written time-major, so with a
capacity of ``L * N`` rows robot ``n`` always owns the slots ``row * N + n``,
a ring of ``L`` steps. :class:`~circle_agent.dqn.her_episodes.RobotEpisodes`
numbers each robot's episodes as its steps are written and keeps where they
start and end, so a goal is drawn from the same robot's same episode
(``random``: any stored step of the same robot, where torchrl's takes any
row of the buffer) whatever the other robots did and wherever the ring
wraps, at O(steps written) per batch and O(rows drawn) per draw. The goal
each step achieved is the task's ``achieved_goal`` of the state it reached,
computed once as the step is written, with whether it is a goal to relabel
with. Each drawn row is picked for relabelling with probability
``her_ratio`` and relabelled where the step its goal comes from achieved a
valid one; the task's functions recompute its reward and both observations.
``done`` and ``terminated`` do not depend on the goal in this task and are
kept. Loading a state dict ends every robot's running episode, since a
resumed run's collector starts every robot afresh.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.data import (
    HindsightStrategy,
    LazyTensorStorage,
    RandomSampler,
    TensorDictReplayBuffer,
)

from circle_agent.dqn.her_episodes import RobotEpisodes, goal_steps
from circle_agent.dqn.keys import TRANSITION_KEYS
from circle_agent.dqn.n_step import STEPS_KEY

RELABELLED_KEY = "relabelled"
"""Set in each sampled row whose goal, reward and observations were relabelled."""
SOURCE_KEY = "goal_source"
"""The slot whose achieved goal relabelled each sampled row (-1: not relabelled)."""

AchievedGoal = Callable[
    [torch.Tensor, torch.Tensor, torch.Tensor], tuple[torch.Tensor, torch.Tensor]
]
RewardFn = Callable[[torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]
Observe = Callable[[torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]


class HindsightReplayBuffer:
    """Replay of ``[num_robots, T]`` collector batches with hindsight relabelling.

    The task supplies ``reward_fn``, ``observe`` and ``achieved_goal`` (the
    TurtleBot's ``Task.goal_functions``); this module knows no task.

    Args:
        capacity: transitions kept, all robots together; a multiple of ``num_robots``.
        num_robots: robots per collector batch (its first batch dimension).
        reward_fn: ``reward_fn(next_position, next_motion, goal) -> reward``
            (``[...]`` or ``[..., 1]``), ``next_motion`` the stored ``("next", motion_key)``.
        observe: ``observe({"position": ..., "heading": ..., "goal": ...}) ->
            observation``, the policy's observation of a state given a goal.
        achieved_goal: ``achieved_goal(position, motion, goal) -> (goal', valid)``,
            the goal that a step reaching ``position`` with ``motion`` achieved in an
            episode commanded ``goal``, and whether it is one to relabel with. Computed
            once per step as it is written; a row whose drawn step achieved no valid
            goal is left as it was stored.
        batch_size: rows per :meth:`sample`.
        her_ratio: probability that a sampled row is relabelled, in ``[0, 1]``.
        strategy: ``future``, ``final``, ``episode`` or ``random`` (torchrl's
            ``HindsightStrategy`` names).
        goal_key, position_key, heading_key, motion_key: where the stored
            transitions keep the episode's goal and the raw state (``position``
            and ``heading`` at the root and under ``"next"``).
        extra_keys: more keys to store and hand back (bookkeeping, diagnostics).
        n_steps, gamma: with ``n_steps`` > 1 a sampled row's transition becomes an
            n-step one after relabelling: the rewards of its goal (relabelled or
            stored) summed over the next ``n_steps`` steps of the same robot's episode
            (fewer where the episode ends, or its newest step is reached), discounted
            by ``gamma``, with the observation, ``done`` and ``terminated`` of the
            window's last step and ``steps_to_next_obs`` its length, as the loss reads
            torchrl's ``MultiStepTransform`` transitions.

    A draw costs less per row the more rows it takes (BENCHMARKS.md, "Timings the
    code's docstrings quoted"): draw many batches at once and split them (the uniform
    path of the project's ``replay_batches``, which ``sampler`` lets it take).
    """

    takes_collector_batches = True
    """``replay_buffer.store`` hands it the collector's ``[num_robots, T]`` batches."""

    def __init__(
        self,
        capacity: int,
        num_robots: int,
        *,
        reward_fn: RewardFn,
        observe: Observe,
        achieved_goal: AchievedGoal,
        batch_size: int = 256,
        her_ratio: float = 0.8,
        strategy: HindsightStrategy | str = "future",
        goal_key: NestedKey = "goal",
        position_key: str = "position",
        heading_key: str = "heading",
        motion_key: str = "heading",
        extra_keys: tuple[NestedKey, ...] = (),
        n_steps: int = 1,
        gamma: float = 0.99,
    ) -> None:
        if num_robots < 1 or capacity < num_robots or capacity % num_robots:
            raise ValueError(
                f"capacity: {capacity} is not a positive multiple of num_robots={num_robots}"
            )
        if not 0.0 <= her_ratio <= 1.0:
            raise ValueError(f"her_ratio: {her_ratio} is not in [0, 1]")
        valid = [item.value for item in HindsightStrategy]
        if strategy not in valid:
            raise ValueError(f"strategy: {strategy!r} is not one of {valid}")
        self.num_robots, self.steps_per_robot = num_robots, capacity // num_robots
        self.batch_size, self.her_ratio = batch_size, float(her_ratio)
        self.strategy = HindsightStrategy(strategy)
        self.reward_fn, self.observe, self.achieved_goal = reward_fn, observe, achieved_goal
        self.goal_key, self.position_key, self.heading_key = goal_key, position_key, heading_key
        self.motion_key = motion_key
        if n_steps < 1:
            raise ValueError(f"n_steps: {n_steps} is not >= 1")
        self.n_steps, self.gamma = int(n_steps), float(gamma)
        state = {position_key, heading_key}
        next_state = {("next", key) for key in (position_key, heading_key, motion_key)}
        self.keys = tuple(
            dict.fromkeys([*TRANSITION_KEYS, goal_key, *state, *next_state, *extra_keys])
        )
        self._buffer = TensorDictReplayBuffer(
            storage=LazyTensorStorage(capacity), sampler=RandomSampler()
        )
        self._episodes = RobotEpisodes(num_robots, self.steps_per_robot)
        # The goal each slot's step achieved and whether it is valid, [robot, ring row].
        self._achieved: torch.Tensor | None = None
        self._achievable: torch.Tensor | None = None

    @property
    def sampler(self) -> RandomSampler:
        """torchrl's sampler that draws the stored rows."""
        return self._buffer.sampler

    def __len__(self) -> int:
        return len(self._buffer)

    @property
    def stored_steps(self) -> int:
        """Steps each robot has in the buffer."""
        return self._episodes.stored

    def extend(self, data: TensorDictBase) -> None:
        """Store a collector batch ``[num_robots, T]`` (robots first, time last)."""
        if data.batch_dims != 2 or data.shape[0] != self.num_robots:
            raise ValueError(
                f"data: batch shape {tuple(data.shape)} is not [num_robots={self.num_robots}, T]"
            )
        if data.shape[1] > self.steps_per_robot:
            raise ValueError(
                f"data: {data.shape[1]} steps per robot exceed the buffer's {self.steps_per_robot}"
            )
        missing = [key for key in self.keys if key not in data.keys(True)]
        if missing:
            raise KeyError(f"data: missing key {missing[0]!r}")
        robots, steps = data.shape
        index = self._buffer.extend(data.select(*self.keys).transpose(0, 1).reshape(-1))
        ring = self._episodes.record(data["next", "done"].reshape(robots, steps))
        if not torch.equal(index, (ring.unsqueeze(-1) * robots + torch.arange(robots)).reshape(-1)):
            raise RuntimeError("storage: rows written out of the robots' ring order")
        self._achieve(data, ring)

    def _achieve(self, data: TensorDictBase, ring: torch.Tensor) -> None:
        """Compute and keep the goals that the steps of ``data`` ``[N, T]`` (written to
        the ring rows ``ring``) achieved."""
        goal, valid = self.achieved_goal(
            data["next", self.position_key], data["next", self.motion_key], data[self.goal_key]
        )
        if self._achieved is None:
            robots = self.num_robots
            self._achieved = goal.new_zeros(robots, self.steps_per_robot, *goal.shape[2:])
            self._achievable = torch.zeros(robots, self.steps_per_robot, dtype=torch.bool)
        self._achieved[:, ring] = goal
        self._achievable[:, ring] = valid

    def sample(self, batch_size: int | None = None) -> TensorDictBase:
        """``batch_size`` stored rows, each drawn for relabelling with probability
        ``her_ratio`` and relabelled where the step its goal comes from achieved a valid one.

        Rows come back with the stored keys, ``"index"`` (their slots), ``"relabelled"``
        and ``"goal_source"`` (the slot whose achieved goal relabelled the row, -1 for
        the others, which are as they were stored).
        """
        batch = self._buffer.sample(batch_size or self.batch_size)
        drawn = (torch.rand(batch.shape[0]) < self.her_ratio).nonzero().squeeze(-1)
        sources = self.goal_sources(batch["index"][drawn])
        robots = self.num_robots
        valid = self._achievable[sources % robots, sources // robots]
        rows, sources = drawn[valid], sources[valid]
        relabel = torch.zeros(batch.shape[0], dtype=torch.bool)
        relabel[rows] = True
        source = torch.full((batch.shape[0],), -1, dtype=torch.long)
        source[rows] = sources
        batch.set(RELABELLED_KEY, relabel)
        batch.set(SOURCE_KEY, source)
        if len(rows):
            self._relabel(batch, rows, sources)
        if self.n_steps > 1:
            self._n_step_returns(batch)
        return batch

    def _n_step_returns(self, batch: TensorDictBase) -> None:
        """Make each row of ``batch`` the n-step transition of its goal (in place)."""
        slots = batch["index"]
        robots, n = self.num_robots, self.n_steps
        robot = slots % robots
        step, _, end = self._episodes.locate(robot, slots // robots)
        length = (end - step + 1).clamp(max=n)  # >= 1: end is at or after the step
        offset = torch.arange(n)
        last = (step + length - 1).unsqueeze(-1)
        window = self._episodes.row(torch.minimum(step.unsqueeze(-1) + offset, last))
        keys = [("next", key) for key in (self.position_key, self.heading_key, self.motion_key)]
        keys += [("next", "done"), ("next", "terminated")]
        steps = self._buffer.storage[(window * robots + robot.unsqueeze(-1)).reshape(-1)]
        steps = steps.select(*keys).reshape(len(slots), n)
        goal = batch.get(self.goal_key).unsqueeze(1).expand(-1, n, -1)
        nxt = steps["next"]
        reward = self.reward_fn(nxt[self.position_key], nxt[self.motion_key], goal)
        reward = reward.reshape(len(slots), n)
        inside = offset < length.unsqueeze(-1)
        discount = self.gamma ** offset.to(reward.dtype)
        stored = batch.get(("next", "reward"))
        total = (reward * discount * inside).sum(-1)
        batch.set(("next", "reward"), total.reshape(stored.shape).to(stored.dtype))
        final = nxt[torch.arange(len(slots)), length - 1]
        observation = self.observe({
            "position": final[self.position_key],
            "heading": final[self.heading_key],
            "goal": batch.get(self.goal_key),
        })
        stored = batch.get(("next", "observation"))
        batch.set(("next", "observation"), observation.reshape(stored.shape).to(stored.dtype))
        for key in ("done", "terminated"):
            batch.set(("next", key), final[key].reshape(batch.get(("next", key)).shape))
        batch.set(STEPS_KEY, length.reshape(-1, 1))

    def state_dict(self) -> dict[str, Any]:
        """The stored transitions and the robots' episodes."""
        return {"buffer": self._buffer.state_dict(), "episodes": self._episodes.state_dict()}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` of a buffer of the same capacity and robots, and
        end every robot's running episode there: a resumed run's collector starts every
        robot afresh, and no goal may come from across the resume. The achieved goals are
        computed again from the stored steps (a checkpoint's ``"reached"`` is ignored)."""
        self._episodes.load_state_dict(state_dict["episodes"])
        self._buffer.load_state_dict(state_dict["buffer"])
        self._episodes.close_running()
        self._achieved = self._achievable = None
        stored = self._episodes.stored
        if stored:
            ring = torch.arange(stored)
            slots = (ring.unsqueeze(-1) * self.num_robots + torch.arange(self.num_robots))
            rows = self._buffer.storage[slots.reshape(-1)].reshape(stored, self.num_robots)
            self._achieve(rows.transpose(0, 1), ring)

    def _relabel(self, batch: TensorDictBase, rows: torch.Tensor, sources: torch.Tensor) -> None:
        """Give ``rows`` of ``batch`` the goals achieved at the slots ``sources``, and the
        rewards and observations of those goals.

        Only the keys relabelling reads are gathered, and only the four it
        writes are written (in place, into the sampled copy).
        """
        robots = self.num_robots
        goal = self._achieved[sources % robots, sources // robots]

        def taken(key: NestedKey) -> torch.Tensor:
            return batch.get(key)[rows]

        next_position = taken(("next", self.position_key))
        next_heading = taken(("next", self.heading_key))
        new = {
            self.goal_key: goal,
            ("next", "reward"): self.reward_fn(
                next_position, taken(("next", self.motion_key)), goal
            ),
            "observation": self.observe({"position": taken(self.position_key),
                                         "heading": taken(self.heading_key), "goal": goal}),
            ("next", "observation"): self.observe(
                {"position": next_position, "heading": next_heading, "goal": goal}
            ),
        }
        for key, value in new.items():
            stored = batch.get(key)
            value = value.reshape(len(rows), *stored.shape[1:]).to(stored.dtype)
            stored.index_copy_(0, rows, value)

    def goal_sources(self, slots: torch.Tensor) -> torch.Tensor:
        """Slots whose achieved goals relabel the transitions in ``slots``.

        Each comes from the same robot's ring, drawn by ``strategy`` among
        its steps in time order, then mapped back to a slot.
        """
        slots = torch.as_tensor(slots, dtype=torch.long)
        robot, row = slots % self.num_robots, slots // self.num_robots
        step, start, end = self._episodes.locate(robot, row)
        source = goal_steps(self.strategy, step, start, end, self._episodes.stored)
        return self._episodes.row(source) * self.num_robots + robot
