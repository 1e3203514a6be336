# torchrl Collector stepping one environment in the training process.
defaults:
  - /schema/collector@_here_: collector
  - _self_

kind: sync
frames_per_batch: 32
total_frames: 200000
init_random_frames: 1000   # uniform random actions before the policy acts
num_workers: 1
