# python -m circle_agent.maze --help
app_name: python -m circle_agent.maze
header: |
  ${hydra.help.app_name}: the talk's tabular Q-learning on a maze; the Q table as the
  last stdout line, heatmaps of Q and V into the run dir.

  usage: ${hydra.help.app_name} [maze=1d|2d] [key=value ...] [-m]
footer: |
  examples:
    ${hydra.help.app_name} maze=1d iterations=300
    ${hydra.help.app_name} maze=2d iterations=3000 "maze.targets=[[0,4],[4,4]]"
template: |
  ${hydra.help.header}
  config groups (group=option):
  ${config_groups:maze,logger}

  ${hydra.help.footer}
  == the default config (override any key: key=value) ==
  $CONFIG
