# Add one in: the report's setup, and each of the default config's changes added to it
# alone (python -m circle_agent.study ablation_add). experiment=report keeps the default's
# position_scale (3 m, the radius); the base here puts back the arena's 10 so that the
# position_scale_3 arm is a change. Runs stop at their first circling evaluation, as in
# the leave-one-out.
seeds: 5
overrides: [experiment=report, env.position_scale=10, train.stop_when=circling]
arms:
  report: []
  obs_xy_heading: [env.obs=xy_heading]
  reward_tangential: [reward=tangential]
  random_starts: [env.random_heading=true, env.start_radius=6.0]
  robots_32: [env.num_robots=32, collector=async]
  episodes_500: [env.max_steps=500]
  gamma_0.97: [loss.gamma=0.97]
  position_scale_3: [env.position_scale=3]
  double_dqn: [loss=double_dqn]
  lr_0.005: [optim.lr=0.005]
  n_steps_5: [loss.n_steps=5]
