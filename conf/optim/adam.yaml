# Adam on the Q network; updates_per_batch gradient steps per collected batch
# (update-to-data ratio = updates_per_batch / collector.frames_per_batch).
defaults:
  - /schema/optim@_here_: adam
  - _self_

lr: 0.005               # the starting rate (with lr_end, it decays from here)
weight_decay: 0.0
max_grad_norm: 10.0
updates_per_batch: 32
compile: false          # true: torch.compile the loss (compiles once per process, then ~2x faster updates)
lr_end: 0.0005          # lr decays linearly to it (logged as train/lr; null: constant) ...
lr_decay_frames: null   # ... over this many frames (null: collector.total_frames), then stays
ema: 0.002              # evaluate, save and export the Q network's moving average (null: itself)
