# @package _global_
# The report's setup (Sec. 2-3): one robot, state (x, y), 21 actions in
# [-1, 1] rad/s, 5000-step episodes from the origin, reward capped at 2 with
# floor 0.3, DQN 2-100-100-21, batch 64, Adam with lr 0.01. What the report
# leaves open (discount, target network, update rate) takes common DQN values.
defaults:
  - override /reward: inverse_cap2_floor
  - override /loss: dqn
  - override /collector: sync   # one robot: nothing to overlap

env:
  obs: xy
  max_steps: 5000
  num_robots: 1
  random_heading: false
  start_radius: 0.0
loss:
  gamma: 0.99
  n_steps: 1      # the report's one-step DQN target
  tau: 0.005
collector:
  frames_per_batch: 32
replay_buffer:
  batch_size: 64
optim:
  lr: 0.01
  ema: null       # the report's own network is its policy, not a moving average
  lr_end: null   # a constant learning rate, as the rows of this preset ran
  updates_per_batch: 8
network:
  layer_norm: null   # as the rows of this preset ran (no LayerNorm)
