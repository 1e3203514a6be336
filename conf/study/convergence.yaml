# Convergence (issue 32): every seed trains for its whole budget (train.stop_when=never), so
# the final policy is the one at the budget, not the first circling one.
seeds: 10
reference: default
# reward=tangential optim.ema=null network.layer_norm=null optim.lr_end=null: the default
# these rows were measured on (until 2026-12-21)
overrides: [train.stop_when=never, reward=tangential, optim.ema=null, network.layer_norm=null,
            optim.lr_end=null]
arms:
  default: []
  soft: [reward=tangential_soft]                          # pays for precision below 0.1 m
  lr_decay: [optim.lr_end=0.0005]                         # lr 0.005 -> 0.0005 over the budget
  soft_lr_decay: [reward=tangential_soft, optim.lr_end=0.0005]
  # tangential_soft times max(0, 1 - turn_cost * omega^2): the ring held with small turns
  smooth: [reward=tangential_smooth]                       # turn_cost 0.5
  smooth_1.5: [reward=tangential_smooth, reward.turn_cost=1.5]
  smooth_ema: [reward=tangential_smooth, optim.ema=0.002]  # the policy: the Q network's average
  # smooth_ema's learner with a dueling head (Q = V + A - mean A) or LayerNorm in the MLP
  smooth_ema_dueling: [reward=tangential_smooth, optim.ema=0.002, network.dueling=true]
  smooth_ema_layer_norm: [reward=tangential_smooth, optim.ema=0.002, network.layer_norm=true]
  # the LayerNorm learner with the learning rate decaying 0.005 -> 0.0005 over the budget
  smooth_ema_layer_norm_lr_decay: [reward=tangential_smooth, optim.ema=0.002, network.layer_norm=true,
                                   optim.lr_end=0.0005]
  # the default's learner with the report's final reward (min(1/e, 2), 0.3 floor), which
  # circled soonest in the leave-one-out at the default
  inverse_cap2_floor_ema_layer_norm_lr_decay: [reward=inverse_cap2_floor, optim.ema=0.002,
                                               network.layer_norm=true, optim.lr_end=0.0005]
