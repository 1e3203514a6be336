# @package _global_
# Goal-conditioned circles with hindsight replay: the best HER arm of the HER study
# (python -m circle_agent.study her, the dense_her arm; README "Goal-conditioned
# circles: does hindsight replay help?"): the tangential reward about each commanded
# circle, the lowest radius errors of the HER arms. Within 200k frames, 10 of 10 seeds
# circled at least 3 of the 4 held-out goals inside the training range (docs/results.md).
defaults:
  - override /goal: random
  - override /reward: tangential
  - override /replay_buffer: her

optim:
  ema: null       # as the HER study's arms ran
  lr_end: null   # a constant learning rate, as the rows of this preset ran
loss:
  n_steps: 1      # the HER study's arms (dense_her_n_step_5: the buffer's 5-step returns)
collector:
  total_frames: 200000
network:
  layer_norm: null   # as the rows of this preset ran (no LayerNorm)
