# torchrl WandbLogger in offline mode: no account, no network. The run folder
# is <run dir>/wandb/offline-run-*; upload later with `wandb sync <folder>`.
defaults:
  - /schema/logger@_here_: wandb
  - _self_

project: circle_agent
group: null
