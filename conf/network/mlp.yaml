# The report's Q network: obs -> 100 -> 100 -> n_actions, ReLU.
defaults:
  - /schema/network@_here_: mlp
  - _self_

num_cells: [100, 100]
activation: relu
