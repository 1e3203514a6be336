# The talk's 5 x 5 maze: start top-left, target bottom-left (x, y with y down).
# The talk's extra-target experiments: maze.targets=[[0,4],[4,4]] and [[0,4],[2,0]].
defaults:
  - /schema/maze@_here_: maze
  - _self_

layout: 2d
targets: [[0, 4]]
