"""n-step transitions (``loss.n_steps``): sums, bootstrap observations and terminal flags
of known trajectories, across batch boundaries, and what a run stores."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from circle_agent.dqn.n_step import STEPS_KEY, NStepTransitions, make_n_step
from circle_agent.dqn.replay_buffer import TRANSITION_KEYS, make_replay_buffer, store
from tests.conftest import compose_config


def batch(first_obs: float, rewards: list[float], terminal_at: list[int]) -> TensorDict:
    """One robot's steps ``[1, T]``: observation ``first_obs + t``, the given rewards."""
    steps = len(rewards)
    obs = torch.arange(steps + 1, dtype=torch.float32).view(1, -1, 1) + first_obs
    terminated = torch.zeros(1, steps, 1, dtype=torch.bool)
    terminated[0, terminal_at] = True
    return TensorDict(
        {
            "observation": obs[:, :-1],
            "action": torch.zeros(1, steps, dtype=torch.long),
            "next": {
                "observation": obs[:, 1:],
                "reward": torch.tensor(rewards, dtype=torch.float32).view(1, -1, 1),
                "done": terminated.clone(),
                "terminated": terminated,
            },
        },
        batch_size=[1, steps],
    )


def column(data: TensorDict, key) -> list[float]:
    return data[key].reshape(-1).tolist()


def _n_step(cfg):
    return make_n_step(cfg.loss, cfg.replay_buffer)


def test_returns_stop_at_a_termination_and_span_the_batches():
    n_step = NStepTransitions(3, gamma=0.5)
    # Steps 0-3 end in a termination at step 3; steps 4, 5, ... are the next episode.
    first = n_step(batch(0.0, [1, 2, 3, 4, 5, 6], terminal_at=[3]))
    # The last 3 steps wait for the next batch's rewards.
    assert column(first, "observation") == [0, 1, 2]
    assert column(first, ("next", "reward")) == [1 + 0.5 * 2 + 0.25 * 3, 2 + 1.5 + 1, 3 + 2]
    assert column(first, STEPS_KEY) == [3, 3, 2]
    assert column(first, ("next", "observation")) == [3, 4, 4]
    # Bootstrapped from step 3's next observation only if the episode went on there.
    assert column(first, ("next", "terminated")) == [False, True, True]
    second = n_step(batch(6.0, [1, 2, 3, 4, 5, 6], terminal_at=[]))
    assert column(second, "observation") == [3, 4, 5, 6, 7, 8]
    assert column(second, ("next", "reward")) == [4, 5 + 3 + 0.25, 6 + 0.5 + 0.5, 2.75, 4.5, 6.25]
    assert column(second, STEPS_KEY) == [1, 3, 3, 3, 3, 3]
    assert column(second, ("next", "observation")) == [4, 7, 8, 9, 10, 11]
    assert not any(column(second, ("next", "terminated"))[1:])


def test_short_batches_wait_until_a_window_is_complete():
    n_step = NStepTransitions(3, gamma=0.9)
    assert n_step(batch(0.0, [1, 1], terminal_at=[])) is None
    out = n_step(batch(2.0, [1, 1], terminal_at=[]))
    assert column(out, "observation") == [0]
    assert column(out, ("next", "reward")) == pytest.approx([1 + 0.9 + 0.81])


def test_a_run_stores_n_step_transitions():
    cfg = compose_config(["loss.n_steps=3", "env.num_robots=4"])
    n_step = _n_step(cfg)
    buffer = make_replay_buffer(cfg.replay_buffer)
    rewards = [[1.0] * 8 for _ in range(4)]
    data = torch.stack([batch(10.0 * row, rewards[row], []) for row in range(4)], 1).squeeze(0)
    store(buffer, data, n_step)
    stored = buffer[:].exclude("index")
    assert len(buffer) == 4 * (8 - 3)
    assert set(stored.keys(True, True)) == {*TRANSITION_KEYS, STEPS_KEY}
    assert (stored[STEPS_KEY] == 3).all()
    torch.testing.assert_close(
        stored["next", "observation"] - stored["observation"], torch.full((20, 1), 3.0)
    )


def test_one_step_builds_nothing_and_bad_settings_name_their_key():
    assert _n_step(compose_config(["loss.n_steps=1"])) is None
    assert _n_step(compose_config([])) is not None  # the default: 5-step returns
    # The hindsight buffer forms its n-step transitions itself, after relabelling.
    her = compose_config(["loss.n_steps=3", "replay_buffer=her", "goal=random"])
    assert _n_step(her) is None
    # Multi-worker batches stack their workers' batches in worker order: rows stay robots.
    for collector in ("collector=multi", "collector=ray"):
        assert _n_step(compose_config(["loss.n_steps=3", collector])) is not None
