# @package _global_
# Goal-conditioned circles with the dense reward (tangential, about each commanded
# circle) and uniform replay: goal_her without hindsight relabelling.
defaults:
  - override /goal: random
  - override /reward: tangential
  - override /replay_buffer: uniform

optim:
  ema: null       # as the HER study's arms ran
  lr_end: null   # a constant learning rate, as the rows of this preset ran
loss:
  n_steps: 1      # one-step returns as in goal_her: the two differ in replay alone
collector:
  total_frames: 200000
network:
  layer_norm: null   # as the rows of this preset ran (no LayerNorm)
