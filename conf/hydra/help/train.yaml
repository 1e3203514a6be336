# python -m circle_agent.train --help
app_name: python -m circle_agent.train
header: |
  ${hydra.help.app_name}: DQN teaches a simulated TurtleBot to drive a circle of radius 3 m.

  usage: ${hydra.help.app_name} [group=option ...] [key=value ...] [-m] [--cfg job] [--hydra-help]
footer: |
  examples:
    ${hydra.help.app_name}                                   # the default config
    ${hydra.help.app_name} experiment=report seed=3          # the report's own setup
    ${hydra.help.app_name} reward=inverse_cap2_floor optim.lr=3e-4 train.stop_when=circling
    ${hydra.help.app_name} -m seed=0,1 reward=inverse_cap10,tangential   # a 4-job sweep
    ${hydra.help.app_name} resume=outputs/2026-12-12/10-00-00   # continue a run in its dir
    ${hydra.help.app_name} --cfg job                         # print the composed config
template: |
  ${hydra.help.header}
  config groups (group=option; conf/<group>/<option>.yaml):
  ${config_groups:env,reward,network,loss,exploration,collector,replay_buffer,optim,logger,eval,checkpoint,experiment}

  top-level keys: seed, resume=RUN_DIR, train.stop_when=never|circling, train.num_threads,
  train.progress_bar, figures.*; any key of the config below can be overridden (key=value).

  ${hydra.help.footer}
  == the default config ==
  $CONFIG
