# TensorDictReplayBuffer on a LazyTensorStorage, uniform sampling.
defaults:
  - /schema/replay_buffer@_here_: uniform
  - _self_

size: 100000
batch_size: 256
