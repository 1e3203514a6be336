# Epsilon as a function of each robot's episode index (report Fig. 4).
defaults:
  - /schema/exploration@_here_: egreedy_episodes
  - _self_

profile: exponential   # eps_end + (eps_init - eps_end) exp(-5 e / episodes) | linear over `episodes`
eps_init: 1.0
eps_end: 0.05
episodes: 100
