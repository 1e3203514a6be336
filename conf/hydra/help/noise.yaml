# python -m circle_agent.noise --help
app_name: python -m circle_agent.noise
header: |
  ${hydra.help.app_name}: the Perlin-noise talk's pictures (noise_1d.png, noise_2d.png,
  ants.png, ants.gif) into the run dir, logged to the run's logger.

  usage: ${hydra.help.app_name} [key=value ...] [logger=wandb|csv|none] [-m]
footer: |
  examples:
    ${hydra.help.app_name}
    ${hydra.help.app_name} octaves=4 ants.time_scale=0.02 logger=wandb
template: |
  ${hydra.help.header}
  config groups (group=option):
  ${config_groups:logger}

  ${hydra.help.footer}
  == the default config (override any key: key=value) ==
  $CONFIG
