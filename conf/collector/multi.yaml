# torchrl MultiSyncCollector: one environment per worker process; every batch
# holds frames_per_batch frames in total.
defaults:
  - sync
  - _self_

kind: multi
num_workers: 2
