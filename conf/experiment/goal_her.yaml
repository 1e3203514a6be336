# @package _global_
# Goal-conditioned circles (issue: drive any commanded circle) with the sparse
# band reward and hindsight replay. A first guess, not yet the best setting
# measured: the HER vs no-HER comparison decides its values.
defaults:
  - override /goal: random
  - override /reward: sparse_band
  - override /replay_buffer: her

collector:
  total_frames: 400000
