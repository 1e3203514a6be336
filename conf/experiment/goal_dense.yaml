# @package _global_
# Goal-conditioned circles with the dense reward (tangential, about each commanded
# circle) and uniform replay: goal_her without hindsight relabelling.
defaults:
  - override /goal: random
  - override /reward: tangential
  - override /replay_buffer: uniform

collector:
  total_frames: 200000
