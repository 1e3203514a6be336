# Hindsight experience replay of the goal-conditioned task (goal=random, or
# goal.in_observation=true): each robot's episodes relabelled within themselves.
defaults:
  - /schema/replay_buffer@_here_: her
  - _self_

kind: her
size: 100000             # transitions, all robots together (rounded down to a multiple of them)
batch_size: 256
her_ratio: 0.8           # share of the sampled transitions that get a hindsight goal
strategy: future         # future | final | episode | random (torchrl's HindsightStrategy)
