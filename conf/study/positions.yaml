# Positions only, the report's sensor (python -m circle_agent.study positions): the default
# config seeing its (x, y) alone, or the last k positions (env.obs=xy_history, torchrl's
# CatFrames), against the default's position and heading; then the same in the report's
# preset. The report's preset runs one robot, about 20x slower per frame: 5 seeds there.
# Runs stop at their first circling evaluation.
seeds: 10
reference: xy_heading
# reward=tangential optim.ema=null network.layer_norm=null optim.lr_end=null: the default
# these rows were measured on (until 2026-12-21)
overrides: [train.stop_when=circling, reward=tangential, optim.ema=null, network.layer_norm=null,
            optim.lr_end=null]
arms:
  xy_heading: []
  xy: [env.obs=xy]
  xy_history_2: [env.obs=xy_history, env.history=2]
  xy_history_4: [env.obs=xy_history, env.history=4]
  # The raw stacked positions with a first layer that starts by seeing the steps between
  # them (network.difference_gain=100), then learns as usual.
  xy_history_2_differences: [env.obs=xy_history, env.history=2, network.difference_gain=100]
  xy_history_4_differences: [env.obs=xy_history, env.history=4, network.difference_gain=100]
  # The position and its step from the previous one over v * dt (env.obs=xy_displacement).
  xy_displacement: [env.obs=xy_displacement]
  # The report's own reward, which the shared reward=tangential would replace.
  report_xy: {overrides: [experiment=report, reward=inverse_cap2_floor], seeds: 5}
  report_xy_history_2: {overrides: [experiment=report, reward=inverse_cap2_floor, env.obs=xy_history, env.history=2], seeds: 5}
  report_xy_history_4: {overrides: [experiment=report, reward=inverse_cap2_floor, env.obs=xy_history, env.history=4], seeds: 5}
