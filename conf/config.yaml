# circle_agent: DQN drives a simulated TurtleBot around a circle.
# Every group below is a folder of options in conf/; each option is checked
# against its schema, which lives beside the code it builds (docs/architecture.md).
defaults:
  - config_schema
  - env: turtlebot
  - reward: tangential_smooth
  - goal: fixed
  - network: mlp
  - loss: double_dqn
  - exploration: egreedy_frames
  - collector: async
  - replay_buffer: uniform
  - optim: adam
  - logger: wandb
  - eval: default
  - checkpoint: default
  - _self_
  - experiment: null
  - override hydra/help: train

seed: 0
resume: null          # resume=RUN_DIR continues that run, in that dir, with its config

train:
  stop_when: never
  num_threads: 1
  progress_bar: true

figures:                           # the report's figures, in <run dir>/figures/
  policy_map_episodes: [1, 10, 100]  # policy maps once every robot has finished k episodes
  policy_map_resolution: 41
  extent: 6.0                      # policy maps cover [-6, 6]^2 m
  returns_window: 20               # moving average of the episode returns

hydra:
  run:
    dir: ${run_dir_or:${resume},outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}}
  output_subdir: ${output_subdir:${resume},${now:%Y-%m-%d_%H-%M-%S}}
  callbacks:
    sweep_failures:
      _target_: circle_agent.run.sweeps.SweepFailures
    collection_resumed:   # garbage collection back on for a multirun (run/startup.py)
      _target_: circle_agent.run.sweeps.CollectionResumedForSweeps
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    name: train          # the log file's name (train.log), as for circle_agent/train.py
    chdir: false
