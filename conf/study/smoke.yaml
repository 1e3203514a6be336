# Two arms, one seed each, a few hundred frames: exercises the study runner end to end
# (python -m circle_agent.study smoke).
seeds: 1
overrides:
  - collector=sync
  - logger=none
  - collector.total_frames=512
  - collector.frames_per_batch=256
  - eval.interval=256
  - eval.steps=200
  - eval.window_start=100
arms:
  default: []
  obs_xy: [env.obs=xy]
