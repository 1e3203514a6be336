# Domain randomisation (issue 35): the default against training on perturbed robots, every
# seed to its whole budget (the final policies go to python -m circle_agent.study.robustness).
# Each robot draws per episode up to: 0.1 m position noise, 0.2 rad heading noise, 0.5 m per
# 1000 steps of drift, 2 steps of delay, a speed 1 +- 0.2 and a turn 1 +- 0.2 times the
# commanded, and 0.1 rad/s of omega noise per step: the middle of the robustness sweep.
seeds: 10
reference: default
# network.layer_norm=true reward=tangential_smooth optim.ema=0.002 optim.lr_end=null: the
# default these rows were measured on (2026-12-21 to 12-22); its `default` rows are the
# convergence study's smooth_ema_layer_norm rows (the same config:
# study.reuse=docs/results/convergence.csv)
overrides: [train.stop_when=never, network.layer_norm=true, reward=tangential_smooth,
            optim.ema=0.002, optim.lr_end=null]
arms:
  default: []
  randomized:
    - env.randomize.position_noise=0.1
    - env.randomize.heading_noise=0.2
    - env.randomize.drift=0.5
    - env.randomize.delay=2
    - env.randomize.speed_error=0.2
    - env.randomize.slip=0.2
    - env.randomize.slip_noise=0.1
