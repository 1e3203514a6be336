# The report's Q network, obs -> 100 -> 100 -> n_actions, ReLU, with a LayerNorm before
# each hidden activation.
defaults:
  - /schema/network@_here_: mlp
  - _self_

num_cells: [100, 100]
activation: relu
layer_norm: true         # LayerNorm before each hidden activation (null or false: none)
dueling: null            # true: value and advantage heads, Q = V + A - mean A
difference_gain: null    # for stacked positions (env.obs=xy_history): the first layer starts
                         # seeing the newest position and this factor times each step between
                         # positions, then trains; 100 = position_scale / (v * control_timestep)
