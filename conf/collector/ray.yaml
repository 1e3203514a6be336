# torchrl RayCollector: num_workers collectors run as Ray actors (on this
# machine or a Ray cluster) and send their batches to the learner, which keeps
# the replay buffer; the learner pushes the policy weights after every batch.
# Each batch holds frames_per_batch frames in total (divisible by num_workers).
defaults:
  - /schema/collector@_here_: ray
  - _self_

kind: ray
frames_per_batch: 256
total_frames: 200000       # rounded up to whole batches (200,192 frames), as torchrl does
init_random_frames: 1024
num_workers: 2
address: null             # null: RAY_ADDRESS if set, else a Ray started for this run; auto | HOST:PORT
num_cpus_per_worker: 1
