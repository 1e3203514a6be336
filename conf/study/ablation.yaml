# Leave one out: the default config, and each of its departures from the report's setup
# put back to the report's choice, one at a time (python -m circle_agent.study ablation).
# Runs stop at their first circling evaluation (train.stop_when=circling): the question is
# whether and when an arm circles, and a run that circles has nothing left to show here.
seeds: 10
# At the default since 2026-12-22 (its rows: docs/results/ablation.csv); the table of the
# 5-step default before it, which has no kept rows, is listed in docs/history.md.
overrides: [train.stop_when=circling]
arms:
  default: []
  obs_xy: [env.obs=xy]                                   # heading -> positions only
  reward_inverse_cap10: [reward=inverse_cap10]           # tangential_smooth -> the report's rewards
  reward_inverse_cap2_floor: [reward=inverse_cap2_floor]
  origin_start: [env.random_heading=false, env.start_radius=0.0]  # random starts -> origin, +x
  one_robot: [env.num_robots=1]                          # 32 robots -> 1, same frames
  episodes_5000: [env.max_steps=5000]                    # 500-step episodes -> 5000
  gamma_0.99: [loss.gamma=0.99]
  position_scale_10: [env.position_scale=10]             # positions over the radius -> the arena
  dqn: [loss=dqn]                                        # double DQN -> DQN
  lr_0.01: [optim.lr=0.01]
  n_step_1: [loss.n_steps=1]                             # 5-step returns -> one-step
  no_layer_norm: [network.layer_norm=false]              # LayerNorm -> the plain MLP
  online_policy: [optim.ema=null]                        # the averaged network -> the online one
  constant_lr: [optim.lr_end=null]                       # the decaying learning rate -> constant
