# @package _global_
# The report's setup (Sec. 2-3): state (x, y), 21 actions in [-1, 1] rad/s,
# 5000-step episodes, reward capped at 2 with floor 0.3, DQN 2-100-100-21,
# batch 64, Adam with lr 0.01.
defaults:
  - override /reward: inverse_cap2_floor
  - override /loss: dqn

env:
  obs: xy
  max_steps: 5000
replay_buffer:
  batch_size: 64
optim:
  lr: 0.01
