# Convergence (issue 32): every seed trains for its whole budget (train.stop_when=never), so
# the final policy is the one at the budget, not the first circling one.
seeds: 10
reference: default
overrides: [train.stop_when=never]
arms:
  default: []
  soft: [reward=tangential_soft]                          # pays for precision below 0.1 m
  lr_decay: [optim.lr_end=0.0005]                         # lr 0.005 -> 0.0005 over the budget
  soft_lr_decay: [reward=tangential_soft, optim.lr_end=0.0005]
