# Convergence (issue 32): every seed trains for its whole budget (train.stop_when=never), so
# the final policy is the one at the budget, not the first circling one.
seeds: 10
reference: default
overrides: [train.stop_when=never]
arms:
  default: []
