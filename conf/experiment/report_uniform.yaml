# @package _global_
# Report Sec. 3.2.2 (Figs. 7, 8): its setup with plain epsilon-greedy (random
# omegas over the whole grid), epsilon annealed per episode. 80 episodes of
# 5000 steps: about 15 minutes here.
defaults:
  - /experiment/report@_here_
  - override /exploration: egreedy_episodes

exploration:
  episodes: 40
collector:
  total_frames: 400000
eval:
  interval: 25000
figures:
  policy_map_episodes: [1, 10, 50]
