# @package _global_
# Goal-conditioned circles with the dense reward (tangential, about each
# commanded circle) and uniform replay. A first guess for the comparison.
defaults:
  - override /goal: random
  - override /reward: tangential
  - override /replay_buffer: uniform

collector:
  total_frames: 400000
