# The report's exploration claims in a setting where learning succeeds: the default
# config with each exploration scheme (python -m circle_agent.study exploration).
# egreedy_frames (the default) anneals epsilon to 0.05 over 50k frames, about 3 episodes
# per robot with 32 robots; the per-episode schemes get the same pace: their exponential
# profile eps_end + (eps_init - eps_end) exp(-5 e / episodes) is at 0.056 after
# episodes=3 episodes of each robot. Runs stop at their first circling evaluation.
seeds: 10
reference: egreedy_frames
# At the default since 2026-12-22 (its rows: docs/results/exploration.csv); the table of the
# 5-step default before it, which has no kept rows, is listed in docs/history.md.
overrides: [train.stop_when=circling]
arms:
  egreedy_frames: []
  egreedy_episodes: [exploration=egreedy_episodes, exploration.episodes=3]
  directional: [exploration=directional, exploration.episodes=3]
  perlin: [exploration=perlin, exploration.episodes=3]
