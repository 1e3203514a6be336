# The talk's 1-D maze (circle_agent/tasks/maze) through the DQN pipeline: one-hot
# states, actions left/right, reward 1 on reaching the target.
defaults:
  - /schema/env@_here_: maze
  - _self_

layout: 1d
targets: [[5, 0]]
random_start: true   # walkers start on random free cells (evaluation: at the start)
max_steps: 20
num_robots: 8        # walkers stepping at once
