"""EGreedyQPolicy against the torchrl composition it replaces."""

from __future__ import annotations

import pytest
import torch
from tensordict.nn import TensorDictSequential
from torchrl.envs import ExplorationType, set_exploration_type

from circle_agent.dqn.egreedy_policy import EGreedyQPolicy, make_exploration_policy
from tests.conftest import compose_config, env_for, exploration_for, q_network_for


@pytest.mark.parametrize("robots", [16, 1])
@pytest.mark.parametrize("mode", [ExplorationType.RANDOM, ExplorationType.DETERMINISTIC])
def test_same_keys_values_and_draws_as_qvalueactor_then_egreedy(robots, mode):
    cfg = compose_config([f"env.num_robots={robots}", "exploration.eps_init=0.5"])
    q_network, exploration = q_network_for(cfg), exploration_for(cfg)
    policy = make_exploration_policy(q_network, exploration)
    assert isinstance(policy, EGreedyQPolicy)
    reference = TensorDictSequential(q_network, exploration)
    env = env_for(cfg, seed=1)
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
    policy = make_exploration_policy(q_network_for(cfg), exploration_for(cfg))
    assert isinstance(policy, TensorDictSequential)
