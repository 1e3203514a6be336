# @package _global_
# Report Sec. 3.2.1 (Figs. 5, 6): its setup with "directional bias" (random
# omegas in [0, 1] only), epsilon annealed per episode. 80 episodes of 5000
# steps: about 15 minutes here.
defaults:
  - /experiment/report@_here_
  - override /exploration: directional

exploration:
  episodes: 40
collector:
  total_frames: 400000
eval:
  interval: 25000
figures:
  policy_map_episodes: [1, 10, 50]
