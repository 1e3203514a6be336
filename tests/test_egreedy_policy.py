"""EGreedyQPolicy against the torchrl composition it replaces."""

from __future__ import annotations

import pytest
import torch
from tensordict.nn import TensorDictSequential
from torchrl.envs import ExplorationType, set_exploration_type

from circle_agent.agent import make_q_network
from circle_agent.egreedy_policy import EGreedyQPolicy
from circle_agent.envs import make_env
from circle_agent.exploration import make_exploration, make_exploration_policy

from .conftest import compose_config


@pytest.mark.parametrize("robots", [16, 1])
@pytest.mark.parametrize("mode", [ExplorationType.RANDOM, ExplorationType.DETERMINISTIC])
def test_same_keys_values_and_draws_as_qvalueactor_then_egreedy(robots, mode):
    cfg = compose_config([f"env.num_robots={robots}", "exploration.eps_init=0.5"])
    q_network, exploration = make_q_network(cfg), make_exploration(cfg)
    policy = make_exploration_policy(q_network, exploration)
    assert isinstance(policy, EGreedyQPolicy)
    reference = TensorDictSequential(q_network, exploration)
    env = make_env(cfg, seed=1)
    state = env.reset()
    for _ in range(20):  # a few states, a few draws each
        outputs, next_draws = [], []
        for module in (policy, reference):
            torch.manual_seed(7)
            with set_exploration_type(mode), torch.no_grad():
                outputs.append(module(state.clone()))
            next_draws.append(torch.rand(()))  # the same number of draws before
        ours, theirs = outputs
        assert next_draws[0] == next_draws[1]
        assert set(ours.keys(True)) == set(theirs.keys(True))
        for key in theirs.keys(True, True):
            assert torch.equal(ours[key], theirs[key]), key
            assert ours[key].dtype == theirs[key].dtype, key
        state = env.step_and_maybe_reset(ours)[1]
    if mode is ExplorationType.RANDOM and robots == 16:  # eps 0.5: some explored, some not
        greedy = reference[0](state.clone())["action"]
        assert 0 < int((policy(state.clone())["action"] != greedy).sum()) < robots


def test_episode_driven_exploration_keeps_the_torchrl_composition():
    cfg = compose_config(["exploration=egreedy_episodes"])
    policy = make_exploration_policy(make_q_network(cfg), make_exploration(cfg))
    assert isinstance(policy, TensorDictSequential)
