# python -m circle_agent.maze: the talk's tabular Q-learning on a maze.
defaults:
  - maze_schema
  - maze: 1d
  - logger: wandb
  - _self_
  - override hydra/help: maze

iterations: 1000   # steps of the random walk
gamma: 0.9
seed: 0

hydra:
  run:
    dir: outputs/maze/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: outputs/multirun/maze/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
