# torchrl Collector stepping one environment in the training process.
defaults:
  - /schema/collector@_here_: sync
  - _self_

kind: sync
frames_per_batch: 256      # 8 steps of the 32 robots
total_frames: 200000       # rounded up to whole batches (200,192 frames), as torchrl does
init_random_frames: 1024   # uniform random actions before the policy acts
num_workers: 1
