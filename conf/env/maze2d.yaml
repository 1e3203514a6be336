# The talk's 5 x 5 maze through the DQN pipeline; env.targets=[[0,4],[4,4]] etc.
defaults:
  - /schema/env@_here_: maze
  - _self_

layout: 2d
targets: [[0, 4]]
random_start: true
max_steps: 50
num_robots: 8
