# python -m circle_agent.noise: the Perlin-noise talk's pictures, into the run dir.
defaults:
  - noise_schema
  - logger: wandb
  - _self_
  - override hydra/help: noise

seed: 0
octaves: 1           # > 1: fractal sum, each octave twice the frequency, half the amplitude
ants:
  count: 200
  steps: 300
  frequency: 0.25    # lattice cells per unit of the 10 x 10 box
  step_size: 0.05
  time_scale: 0.0    # > 0: the field drifts, noise(x, y, t)
  gif: true

hydra:
  run:
    dir: outputs/noise/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: outputs/multirun/noise/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
