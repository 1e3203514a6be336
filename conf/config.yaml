# circle_agent: DQN drives a simulated TurtleBot around a circle.
# Every group below is a folder of options in conf/; each option is checked
# against its schema in circle_agent/config.py.
defaults:
  - config_schema
  - env: turtlebot
  - reward: tangential
  - network: mlp
  - loss: double_dqn
  - exploration: egreedy_frames
  - collector: sync
  - replay_buffer: uniform
  - optim: adam
  - logger: wandb
  - eval: default
  - _self_
  - experiment: null

seed: 0

train:
  stop_when: never
  num_threads: 1
  progress_bar: true

hydra:
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
