# Checkpoints for resuming: checkpoints/step-<frames>.pt every `interval`
# frames, on SIGINT/SIGTERM and at the end; the newest `keep` stay.
defaults:
  - /schema/checkpoint@_here_: checkpoint
  - _self_

interval: 20000
keep: 3
replay_buffer: false   # true: also save the replay buffer (about 10 MB per 100k transitions)
