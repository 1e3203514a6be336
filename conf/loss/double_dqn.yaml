# Double DQN (van Hasselt et al. 2016): the online net picks the next action,
# the target net values it.
defaults:
  - dqn
  - _self_

double_dqn: true
