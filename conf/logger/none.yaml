# No metrics logger (checkpoints and trajectory plots are still written).
defaults:
  - /schema/logger@_here_: none
  - _self_

kind: none
