# The talk's 1-D maze: cells 0..5, the walker starts at 3, the target is cell 5.
defaults:
  - /schema/maze@_here_: maze
  - _self_

layout: 1d
targets: [[5, 0]]
