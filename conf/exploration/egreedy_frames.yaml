# torchrl EGreedyModule: epsilon falls linearly with collected frames.
defaults:
  - /schema/exploration@_here_: egreedy_frames
  - _self_

eps_init: 1.0
eps_end: 0.05
annealing_frames: 50000
