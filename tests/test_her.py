"""Hindsight relabelling of batched multi-robot data: goals stay within a robot's own episode."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.data import HERReplayBuffer, LazyTensorStorage

from circle_agent.dqn.her import HindsightReplayBuffer
from circle_agent.dqn.her_episodes import RobotEpisodes

BAND = 0.25


def band_reward(next_position, next_heading, goal):
    """1 within ``BAND`` of the goal circle, else 0."""
    radius = (next_position - goal[..., 1:3]).norm(dim=-1)
    return ((radius - goal[..., 0]).abs() < BAND).float()


def circle_achieved_goal(position, goal, radius_range=(1.0, 5.0)):
    """The circle about the commanded centre through ``position``, the radius clipped to
    ``radius_range``: in these synthetic runs it names the step that reached it."""
    centre = goal[..., 1:3]
    radius = (position - centre).norm(dim=-1, keepdim=True).clamp(*radius_range)
    return torch.cat([radius, centre.expand(*radius.shape[:-1], 2)], dim=-1)


def about_centre(position, motion, goal):
    """The circle about the commanded centre through ``position``, always valid: in
    these synthetic runs it names the step that reached it."""
    return circle_achieved_goal(position, goal), torch.ones(position.shape[:-1], dtype=torch.bool)


def goal_frame(position, heading, goal):
    """Position about the goal's centre scaled by its radius, and the heading."""
    return torch.cat([(position - goal[..., 1:3]) / goal[..., :1], heading], dim=-1)


def observe_goal_frame(state):
    """:func:`goal_frame` of a state as the buffer gives it (``GoalFunctions.observe``)."""
    return goal_frame(state["position"], state["heading"], state["goal"])


class Robots:
    """Synthetic runs of ``len(lengths)`` robots; robot ``n``'s episodes last ``lengths[n]`` steps.

    Step ``tau`` of robot ``n`` reaches a point at a distance from its goal's
    centre (in ``[1.1, 4]``, within the clipping range) that no other step of
    any robot has, so the achieved goal names the step it came from. Goals
    differ per robot and episode.
    """

    def __init__(self, lengths: list[int], total_steps: int):
        self.lengths, self.total = lengths, total_steps
        robots = len(lengths)
        tau = torch.arange(total_steps).expand(robots, -1)
        length = torch.tensor(lengths).unsqueeze(-1)
        self.episode, self.step = tau // length, tau % length
        self.robot = torch.arange(robots).unsqueeze(-1).expand_as(tau)
        radius = 2.0 + 0.5 * ((self.robot + self.episode) % 3)
        centre = torch.stack([self.robot - 1.0, 0.5 * (self.episode % 2)], dim=-1)
        self.goal = torch.cat([radius.unsqueeze(-1), centre], dim=-1)
        uid = 1e-4 * (self.robot * total_steps + tau)
        distance = 2.5 + 1.4 * torch.sin(0.7 * tau + self.robot) + uid
        angle = 0.1 * tau
        self.heading = torch.stack([angle.cos(), angle.sin()], dim=-1)
        self.next_heading = torch.stack([(angle + 0.1).cos(), (angle + 0.1).sin()], dim=-1)
        self.position = centre + (distance - 0.005).unsqueeze(-1) * self.heading
        self.next_position = centre + distance.unsqueeze(-1) * self.next_heading

    def batch(self, first: int, steps: int) -> TensorDict:
        """Steps ``first`` to ``first + steps`` of every robot: a collector batch ``[N, T]``."""
        cut = slice(first, first + steps)
        goal, done = self.goal[:, cut], self.step[:, cut] == torch.tensor(self.lengths)[:, None] - 1
        position, heading = self.position[:, cut], self.heading[:, cut]
        nxt, next_heading = self.next_position[:, cut], self.next_heading[:, cut]
        return TensorDict(
            {
                "observation": goal_frame(position, heading, goal),
                "action": torch.zeros(*done.shape, dtype=torch.long),
                "goal": goal,
                "position": position,
                "heading": heading,
                "robot": self.robot[:, cut],
                "episode": self.episode[:, cut],
                "tau": torch.arange(first, first + steps).expand(done.shape),
                "next": {
                    "observation": goal_frame(nxt, next_heading, goal),
                    "reward": band_reward(nxt, next_heading, goal).unsqueeze(-1),
                    "done": done.unsqueeze(-1),
                    "terminated": torch.zeros(*done.shape, 1, dtype=torch.bool),
                    "position": nxt,
                    "heading": next_heading,
                },
            },
            batch_size=done.shape,
        )


def filled_buffer(robots: Robots, capacity_steps: int, batch_steps: int = 10, **kwargs):
    buffer = HindsightReplayBuffer(
        capacity_steps * len(robots.lengths),
        len(robots.lengths),
        reward_fn=band_reward,
        observe=observe_goal_frame,
        achieved_goal=about_centre,
        extra_keys=("robot", "episode", "tau"),
        **kwargs,
    )
    for first in range(0, robots.total, batch_steps):
        buffer.extend(robots.batch(first, batch_steps))
    return buffer


def valid_sources(robots: Robots, batch, strategy: str, capacity_steps: int):
    """``[B, N * total]``: which steps of which robot may give each sampled row's goal."""
    taus = torch.arange(robots.total).repeat(len(robots.lengths))
    same_robot = robots.robot.reshape(-1) == batch["robot"].unsqueeze(-1)
    same_episode = same_robot & (robots.episode.reshape(-1) == batch["episode"].unsqueeze(-1))
    stored = taus >= robots.total - capacity_steps
    if strategy == "future":
        # The step itself or a later one: the goal a step achieves is the state it reached.
        return same_episode & stored & (taus >= batch["tau"].unsqueeze(-1))
    if strategy == "episode":
        return same_episode & stored
    if strategy == "final":
        last = torch.where(same_episode & stored, taus, -1).max(-1).values
        return same_episode & (taus == last.unsqueeze(-1))
    return same_robot & stored  # random: any stored step of the same robot


def source_steps(robots: Robots, batch, allowed):
    """For each row, the allowed step (``robot * total + tau``) that achieved its goal, or -1."""
    reached = circle_achieved_goal(robots.next_position.reshape(-1, 2), batch["goal"].unsqueeze(1))
    match = ((reached - batch["goal"].unsqueeze(1)).abs().max(-1).values < 1e-5) & allowed
    return torch.where(match, torch.arange(match.shape[-1]), -1).max(-1).values


LENGTHS = [7, 12, 20]


def test_robot_episodes_locate_steps_and_episodes_in_time_order():
    # Two robots, a ring of 5 steps, 6 steps written: step 0 is overwritten.
    # Robot 0 ends episodes after steps 1 and 5, robot 1 after step 3.
    episodes = RobotEpisodes(2, 5)
    assert episodes.record(torch.tensor([[0, 1, 0], [0, 0, 0]])).tolist() == [0, 1, 2]
    assert episodes.record(torch.tensor([[0, 0, 1], [1, 0, 0]])).tolist() == [3, 4, 0]
    assert (episodes.stored, episodes.first) == (5, 1)
    robot = torch.tensor([0, 0, 0, 1, 1, 1])
    tau = torch.tensor([1, 3, 5, 2, 4, 5])
    step, start, end = episodes.locate(robot, tau % 5)
    assert step.tolist() == (tau - 1).tolist()
    # Time-order positions (tau - 1) of each step's episode's first and last stored steps.
    assert start.tolist() == [0, 1, 1, 0, 3, 3]
    assert end.tolist() == [0, 4, 4, 2, 4, 4]
    assert episodes.row(step).tolist() == (tau % 5).tolist()


@pytest.mark.parametrize("strategy", ["future", "final", "episode", "random"])
@pytest.mark.parametrize("capacity_steps", [64, 16], ids=["unwrapped", "wrapped"])
def test_relabelled_goals_come_from_the_same_robot_and_episode(strategy, capacity_steps):
    # Wrapped: 50 steps into rings of 16. Robot 2's ring then holds the end of
    # its episode 1 (steps 34-39, the start overwritten) and its running
    # episode 2 (40-49), written into the slots of steps 20-33.
    torch.manual_seed(0)
    robots = Robots(LENGTHS, total_steps=50)
    buffer = filled_buffer(robots, capacity_steps, her_ratio=1.0, strategy=strategy)
    assert buffer.stored_steps == min(50, capacity_steps)
    batch = buffer.sample(3000)
    assert batch["relabelled"].all()
    # Every stored row is one of the last capacity_steps steps of its robot.
    assert (batch["tau"] >= 50 - capacity_steps).all()
    allowed = valid_sources(robots, batch, strategy, capacity_steps)
    source = source_steps(robots, batch, allowed)
    # Each goal is the achieved goal of an allowed step: none from another robot or episode.
    assert (source >= 0).all(), f"{(source < 0).sum()} goals from outside the allowed steps"
    source_tau = source % robots.total
    if strategy in ("future", "episode"):
        assert (source_tau > batch["tau"]).float().mean() > 0.3  # not only the step itself
    if strategy == "episode":
        assert (source_tau < batch["tau"]).float().mean() > 0.2  # earlier steps too
    if strategy == "random":
        other_episode = robots.episode[batch["robot"], source_tau] != batch["episode"]
        assert other_episode.float().mean() > 0.3


@pytest.mark.parametrize("strategy", ["future", "final", "episode"])
def test_episodes_of_one_step_fill_the_ring_and_keep_their_own_goals(strategy):
    # Robot 0 ends an episode every step: its ring holds as many episodes as steps.
    torch.manual_seed(10)
    robots = Robots([1, 3], total_steps=40)
    buffer = filled_buffer(robots, 8, batch_steps=8, her_ratio=1.0, strategy=strategy)
    batch = buffer.sample(1000)
    source = source_steps(robots, batch, valid_sources(robots, batch, strategy, 8))
    assert (source >= 0).all()
    alone = batch["robot"] == 0
    assert alone.any() and (source[alone] % robots.total == batch["tau"][alone]).all()


def test_future_goals_cover_the_rest_of_the_episode_uniformly():
    torch.manual_seed(1)
    robots = Robots([20], total_steps=20)
    buffer = filled_buffer(robots, 20, batch_steps=20, her_ratio=1.0, strategy="future")
    batch = buffer.sample(20000)
    source = source_steps(robots, batch, valid_sources(robots, batch, "future", 20))
    first = batch["tau"] == 0
    counts = torch.bincount(source[first] % robots.total, minlength=20).float()
    expected = first.sum() / 20
    assert (counts - expected).abs().max() < 5 * expected.sqrt()


def test_her_ratio_zero_gives_the_stored_transitions():
    torch.manual_seed(2)
    robots = Robots(LENGTHS, total_steps=50)
    buffer = filled_buffer(robots, 16, her_ratio=0.0)
    batch = buffer.sample(500)
    assert not batch["relabelled"].any()
    robot, tau = batch["robot"], batch["tau"]
    first = tau - tau % 10  # the collector batch each row came from
    for row in range(0, 500, 50):
        stored = robots.batch(int(first[row]), 10)[int(robot[row]), int(tau[row] - first[row])]
        for key in stored.keys(True, True):
            assert torch.equal(batch[row][key], stored[key]), key


def test_her_ratio_one_recomputes_goal_reward_and_observations():
    torch.manual_seed(3)
    robots = Robots(LENGTHS, total_steps=50)
    buffer = filled_buffer(robots, 64, her_ratio=1.0, strategy="future")
    batch = buffer.sample(2000)
    robot, tau, goal = batch["robot"], batch["tau"], batch["goal"]
    assert (goal != robots.goal[robot, tau]).any(-1).all()
    nxt, next_heading = robots.next_position[robot, tau], robots.next_heading[robot, tau]
    reward = band_reward(nxt, next_heading, goal)
    assert torch.equal(batch["next", "reward"].squeeze(-1), reward)
    # Relabelling with the step's own reached circle succeeds, so rewards of 1 abound.
    assert 0.2 < reward.mean() < 0.9
    position, heading = robots.position[robot, tau], robots.heading[robot, tau]
    assert torch.allclose(batch["observation"], goal_frame(position, heading, goal))
    assert torch.allclose(batch["next", "observation"], goal_frame(nxt, next_heading, goal))


def test_intermediate_ratio_relabels_a_binomial_share_and_leaves_the_rest():
    torch.manual_seed(4)
    robots = Robots(LENGTHS, total_steps=50)
    buffer = filled_buffer(robots, 16, her_ratio=0.3, strategy="episode")
    batch = buffer.sample(4000)
    relabelled = batch["relabelled"]
    sd = (4000 * 0.3 * 0.7) ** 0.5
    assert abs(relabelled.sum().item() - 1200) < 4 * sd
    kept = ~relabelled
    assert torch.equal(batch["goal"][kept], robots.goal[batch["robot"], batch["tau"]][kept])
    stored_reward = robots.batch(0, 50)["next", "reward"][batch["robot"], batch["tau"]]
    assert torch.equal(batch["next", "reward"][kept], stored_reward[kept])


def test_sampling_leaves_the_storage_untouched():
    torch.manual_seed(5)
    buffer = filled_buffer(Robots(LENGTHS, total_steps=50), 16, her_ratio=1.0)
    buffer.sample(1000)
    buffer.her_ratio = 0.0
    batch = buffer.sample(1000)
    robots = Robots(LENGTHS, total_steps=50)
    assert torch.equal(batch["goal"], robots.goal[batch["robot"], batch["tau"]])


def test_sampling_is_deterministic_given_the_seed():
    robots = Robots(LENGTHS, total_steps=50)
    batches = []
    for _ in range(2):
        torch.manual_seed(6)
        batches.append(filled_buffer(robots, 16, her_ratio=0.5).sample(300))
    assert (batches[0] == batches[1]).all()


def test_state_dict_round_trip_samples_the_same():
    robots = Robots(LENGTHS, total_steps=50)
    buffer = filled_buffer(robots, 16, her_ratio=0.5, strategy="final")
    restored = HindsightReplayBuffer(
        48,
        3,
        reward_fn=band_reward,
        observe=observe_goal_frame,
        achieved_goal=about_centre,
        her_ratio=0.5,
        strategy="final",
    )
    restored.load_state_dict(buffer.state_dict())
    assert restored.stored_steps == 16 and len(restored) == 48
    batches = []
    for source in (buffer, restored):
        torch.manual_seed(9)
        batches.append(source.sample(300))
    assert (batches[0] == batches[1]).all()
    with pytest.raises(ValueError, match="state_dict"):
        filled_buffer(robots, 20).load_state_dict(buffer.state_dict())


@pytest.mark.parametrize("strategy", ["future", "final", "episode"])
def test_no_goal_crosses_a_resume(strategy):
    # 45 steps, then a resume: every robot is mid-episode (robot 0 in steps 42-48, robot 1
    # in 36-47, robot 2 in 40-59). The resumed collector starts each robot afresh, so the
    # steps written after the resume belong to new episodes.
    torch.manual_seed(11)
    robots = Robots(LENGTHS, total_steps=60)
    buffer, restored = (
        filled_buffer(Robots(LENGTHS, total_steps=0), 64, her_ratio=1.0, strategy=strategy)
        for _ in range(2)
    )
    for first in range(0, 45, 5):
        buffer.extend(robots.batch(first, 5))
    restored.load_state_dict(buffer.state_dict())
    for first in range(45, 60, 5):
        restored.extend(robots.batch(first, 5))
    batch = restored.sample(4000)
    before = batch["tau"] < 45
    anywhere = robots.robot.reshape(-1) == batch["robot"].unsqueeze(-1)
    source_tau = source_steps(robots, batch, anywhere) % robots.total
    assert before.any() and (~before).any()
    assert (source_tau[before] < 45).all(), "a goal from after the resume"
    assert (source_tau[~before] >= 45).all(), "a goal from before the resume"
    # Episodes that ended before the resume keep their own goals as they were.
    ended = before & (robots.episode[batch["robot"], torch.full_like(batch["tau"], 44)]
                      != batch["episode"])
    assert ended.any()
    assert (robots.episode[batch["robot"], source_tau][ended] == batch["episode"][ended]).all()


def test_a_resume_closes_only_episodes_that_have_steps():
    episodes = RobotEpisodes(2, 8)
    episodes.record(torch.tensor([[0, 0, 0], [0, 0, 1]]))  # robot 1's episode ended at step 2
    episodes.close_running()
    assert episodes.ended.tolist() == [1, 1]
    episodes.record(torch.tensor([[0, 1], [0, 1]]))
    _, start, end = episodes.locate(torch.tensor([0, 0, 1, 1]), torch.tensor([2, 3, 2, 3]))
    assert (start.tolist(), end.tolist()) == ([0, 3, 0, 3], [2, 4, 2, 4])


def real_buffer(strategy: str, reward: str, steps: int = 200, overrides: tuple = ()):
    """A hindsight buffer of the task's own functions filled by 8 robots of
    ``goal=random`` driving random omegas for ``steps`` steps (25-step episodes)."""
    from circle_agent.run.build import build_learner
    from tests.conftest import compose_config, task_for

    cfg = compose_config(["experiment=goal_her", f"reward={reward}", "env.num_robots=8",
                          "env.max_steps=25", "replay_buffer.her_ratio=1.0",
                          f"replay_buffer.strategy={strategy}", *overrides])
    task = task_for(cfg)
    buffer = build_learner(cfg, task).buffer
    env = task.make_env(seed=3)
    torch.manual_seed(3)
    rollout = env.rollout(steps, break_when_any_done=False)
    for first in range(0, steps, 50):
        buffer.extend(rollout[:, first:first + 50])
    return buffer, task


@pytest.mark.parametrize("strategy", ["future", "final", "episode", "random"])
def test_a_step_relabelled_with_its_own_circle_is_paid_the_full_band(strategy):
    torch.manual_seed(12)
    buffer, task = real_buffer(strategy, "sparse_band")
    batch = buffer.sample(20000)
    relabelled, source = batch["relabelled"], batch["goal_source"]
    own = relabelled & (source == batch["index"])
    assert own.sum() >= 5
    assert (batch["next", "reward"][own] == 1).all()
    # Rows not relabelled (their drawn step drove no circle training commands) are the
    # stored ones; the relabelled goals all lie in the training range.
    assert (source[~relabelled] == -1).all()
    goal = batch["goal"][relabelled]
    assert ((goal[:, 0] >= 1) & (goal[:, 0] <= 5)).all()
    assert (goal[:, 1:].abs().amax(-1) + goal[:, 0] <= task.goals.reach + 1e-5).all()


def test_held_out_circles_are_never_drawn_nor_relabelled():
    # Hold out a circle the random drive relabels with, then train with a 1 m margin.
    torch.manual_seed(13)
    buffer, _ = real_buffer("episode", "sparse_band")
    batch = buffer.sample(20000)
    circle = batch["goal"][batch["relabelled"]][0]
    held_out = "goal.held_out=[[{:.3f},{:.3f},{:.3f}]]".format(*circle.tolist())

    def near(goals: torch.Tensor) -> int:
        return int(((goals - circle).abs().amax(-1) < 1.0).sum())

    counts = {}
    for margin in ("null", "1.0"):
        torch.manual_seed(13)
        buffer, task = real_buffer(
            "episode", "sparse_band", overrides=(held_out, f"goal.held_out_margin={margin}")
        )
        batch = buffer.sample(20000)
        drawn = torch.from_numpy(task.goals.draw(5000, np.random.RandomState(0)))
        counts[margin] = near(batch["goal"][batch["relabelled"]]), near(drawn)
    assert min(counts["null"]) > 20, counts
    assert counts["1.0"] == (0, 0), counts


@pytest.mark.parametrize("strategy", ["future", "random"])
@pytest.mark.parametrize("capacity_steps", [64, 16], ids=["unwrapped", "wrapped"])
def test_n_step_returns_are_formed_after_relabelling_within_the_episode(strategy, capacity_steps):
    torch.manual_seed(14)
    n, gamma = 4, 0.9
    robots = Robots(LENGTHS, total_steps=50)
    buffer = filled_buffer(robots, capacity_steps, her_ratio=0.5, strategy=strategy,
                           n_steps=n, gamma=gamma)
    batch = buffer.sample(3000)
    robot, tau, goal = batch["robot"], batch["tau"], batch["goal"]
    assert batch["relabelled"].any() and (~batch["relabelled"]).any()
    # By hand: the steps of the same robot's episode from tau on, at most n, none beyond
    # the newest step written (49).
    last_of_episode = (robots.episode[robot] == batch["episode"].unsqueeze(-1)).long()
    last_of_episode = (last_of_episode * torch.arange(50)).max(-1).values
    length = torch.minimum(last_of_episode - tau + 1, torch.tensor(n))
    assert torch.equal(batch["steps_to_next_obs"].squeeze(-1), length)
    assert (length < n).any() and (length == n).any()
    expected = torch.zeros(len(tau))
    for k in range(n):
        at = (tau + k).clamp(max=49)
        paid = band_reward(robots.next_position[robot, at], None, goal)
        expected += (k < length) * gamma**k * paid
    torch.testing.assert_close(batch["next", "reward"].squeeze(-1), expected)
    end = tau + length - 1
    final = goal_frame(robots.next_position[robot, end], robots.next_heading[robot, end], goal)
    torch.testing.assert_close(batch["next", "observation"], final)
    done = robots.step[robot, end] == torch.tensor(LENGTHS)[robot] - 1
    assert torch.equal(batch["next", "done"].squeeze(-1), done)
    # The first observation stays that of the sampled step, about its goal.
    start = goal_frame(robots.position[robot, tau], robots.heading[robot, tau], goal)
    torch.testing.assert_close(batch["observation"], start)


def test_a_her_run_with_five_step_returns_trains(tmp_path):
    from circle_agent.run.trainer import train
    from tests.conftest import TINY_RUN, compose_config

    summary = train(compose_config([*TINY_RUN, "experiment=goal_her", "loss.n_steps=5",
                                    "logger=none", "collector=sync"]), tmp_path)
    assert summary["frames"] == 640 and summary["updates"] > 0


def test_circle_achieved_goal_keeps_the_centre_and_clips_the_radius():
    goal = torch.tensor([[3.0, 1.0, -1.0]] * 3)
    position = torch.tensor([[1.0, -0.5], [3.0, -1.0], [10.0, -1.0]])
    achieved = circle_achieved_goal(position, goal)
    assert torch.allclose(achieved[:, 0], torch.tensor([1.0, 2.0, 5.0]))
    assert torch.equal(achieved[:, 1:], goal[:, 1:])


def test_bad_input_names_what_is_wrong():
    robots = Robots(LENGTHS, total_steps=20)
    buffer = filled_buffer(robots, 16, her_ratio=0.5)
    with pytest.raises(KeyError, match="'goal'"):
        buffer.extend(robots.batch(0, 10).exclude("goal"))
    with pytest.raises(ValueError, match="num_robots=3"):
        buffer.extend(robots.batch(0, 10)[:2])
    with pytest.raises(ValueError, match="exceed"):
        buffer.extend(robots.batch(0, 20))
    with pytest.raises(ValueError, match="strategy"):
        HindsightReplayBuffer(
            30,
            3,
            reward_fn=band_reward,
            observe=observe_goal_frame,
            achieved_goal=about_centre,
            strategy="later",
        )
    with pytest.raises(ValueError, match="capacity"):
        HindsightReplayBuffer(
            31, 3, reward_fn=band_reward, observe=observe_goal_frame, achieved_goal=about_centre
        )


def torchrl_goals_from_another(strategy: str, capacity: int, rows) -> tuple[float, float]:
    """torchrl's ``HERReplayBuffer`` (her_ratio 1) fed ``rows(batch)`` of four ``[2, 25]`` batches.

    Each achieved goal names its robot, episode and step. Returns the shares
    of relabelled goals from another robot, and from another episode of the
    same robot.
    """
    buffer = HERReplayBuffer(
        lambda td: torch.zeros(td.shape[0], 1),
        her_ratio=1.0,
        strategy=strategy,
        goal_key="goal",
        achieved_goal_key="achieved",
        storage=LazyTensorStorage(capacity),
    )
    robots = Robots([7, 11], total_steps=100)
    for first in range(0, 100, 25):
        batch = robots.batch(first, 25)
        batch["achieved"] = torch.stack(
            [batch["robot"], batch["episode"], batch["tau"]], -1
        ).float()
        buffer.extend(rows(batch))
    sample = buffer.sample(4000)
    goal = sample["goal"]
    other_robot = goal[:, 0] != sample["robot"]
    other_episode = ~other_robot & (goal[:, 1] != sample["episode"])
    return other_robot.float().mean().item(), other_episode.float().mean().item()


@pytest.mark.parametrize("strategy", ["future", "final", "episode"])
def test_torchrl_her_on_interleaved_robots_takes_goals_from_other_robots(strategy):
    # Collector batches [2, 25] flattened robot-major, as the project's replay buffer stores them.
    torch.manual_seed(7)
    other_robot, _ = torchrl_goals_from_another(strategy, 1000, lambda batch: batch.reshape(-1))
    assert other_robot > 0.05


@pytest.mark.parametrize("strategy", ["future", "final", "episode"])
def test_torchrl_her_per_robot_crosses_episodes_after_wrapping(strategy):
    # One buffer for robot 1 alone (episodes of 11 steps), 100 steps written
    # into 32 slots: only future stays within the episode.
    torch.manual_seed(8)
    other_robot, other_episode = torchrl_goals_from_another(strategy, 32, lambda batch: batch[1])
    assert other_robot == 0.0
    if strategy == "future":
        assert other_episode == 0.0
    else:
        assert other_episode > 0.1


def test_a_her_run_resumes_with_its_buffer_whole(tmp_path):
    """``checkpoint.replay_buffer=true`` with HER: the resumed run starts from the same
    per-robot rings (every step of every robot), not an empty buffer."""
    from circle_agent.run.trainer import Trainer, train
    from tests.conftest import TINY_RUN, compose_config

    overrides = [*TINY_RUN, "experiment=goal_her", "checkpoint.replay_buffer=true",
                 "logger=none", "collector=sync"]
    first = train(compose_config(overrides), tmp_path)
    robots = 16  # TINY_RUN's env.num_robots
    extended = compose_config([*overrides, "collector.total_frames=960"])
    resumed = Trainer(extended, tmp_path, "her", resume=True)
    try:
        assert resumed.state.progress.frames == first["frames"] == 640
        assert resumed.buffer.stored_steps == 640 // robots
        assert len(resumed.buffer) == 640
        batch = resumed.buffer.sample(64)
        assert batch["observation"].shape == (64, resumed.task.observation_size)
    finally:
        resumed.collector.shutdown()
        resumed.hooks.close()  # the evaluator, the bar
