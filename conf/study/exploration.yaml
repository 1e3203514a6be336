# The report's exploration claims in a setting where learning succeeds: the default
# config with each exploration scheme (python -m circle_agent.study exploration).
# egreedy_frames anneals epsilon to 0.05 over 50k frames (about 3 episodes per robot with
# 32 robots); the other three follow each robot's episodes with their own schedules.
seeds: 10
reference: egreedy_frames
arms:
  egreedy_frames: [exploration=egreedy_frames]
  egreedy_episodes: [exploration=egreedy_episodes]
  directional: [exploration=directional]
  perlin: [exploration=perlin]
