# TensorDictPrioritizedReplayBuffer (Schaul et al. 2016); priorities are the
# loss's TD errors.
defaults:
  - /schema/replay_buffer@_here_: prioritized
  - _self_

size: 100000
batch_size: 256
alpha: 0.6
beta: 0.4
