# DQN (Mnih et al. 2015) with a target network.
defaults:
  - /schema/loss@_here_: dqn
  - _self_

double_dqn: false
loss_function: l2
gamma: 0.97
n_steps: 5               # n-step returns (torchrl MultiStepTransform on the stored transitions); 5: README "Fewer frames to circling"
target_update: soft      # soft: Polyak averaging with tau per update | hard: copy every hard_update_interval updates
tau: 0.02
hard_update_interval: 1000
fast: true               # the fused step (dqn/fused_update.py): torchrl's numbers to float rounding, written out on flat buffers | false: torchrl DQNLoss, autograd, Adam, SoftUpdate as they are
