# The report's two presets (docs/report.md): its setup with epsilon annealed per episode and
# random omegas over the whole grid (report_uniform, Sec. 3.2.2) or over [0, 1] only
# (report_directional, Sec. 3.2.1, "directional bias"). Each preset pins its own reward,
# learner and budget (400k frames, 80 episodes of 5000 steps from the origin); runs stop at
# their first circling evaluation.
seeds: 5
reference: report_uniform
overrides: [train.stop_when=circling]
arms:
  report_uniform: [experiment=report_uniform]
  report_directional: [experiment=report_directional]
