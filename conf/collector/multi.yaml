# torchrl MultiSyncCollector: one environment per worker process; every batch
# holds frames_per_batch frames in total.
defaults:
  - /schema/collector@_here_: multi
  - _self_

kind: multi
frames_per_batch: 256
total_frames: 200000       # rounded up to whole batches (200,192 frames), as torchrl does
init_random_frames: 1024
num_workers: 2
start_method: fork   # fork | spawn: how the workers start (spawn: seconds each)
