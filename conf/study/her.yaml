# Goal-conditioned circles with and without hindsight replay (python -m circle_agent.study her).
# Training draws a circle per robot per episode (goal=random: R in [1, 5] m, centres inside
# the arena); success is the final policy on the four held-out circles of goal.held_out
# (results.csv: held_out_circling, 0-4 of the four inside the training range, and
# held_out_goals, the two outside_ ones too), with the usual first circling
# of the 3 m evaluation circle beside it. The fixed 3 m task with the goal in the
# observation asks whether HER still helps, or costs, where its relabelling has little to
# do. The arms name their groups, not the presets: dense_her is experiment=goal_her, dense
# is experiment=goal_dense. Budget: 200k frames, the one measured (README). One-step returns
# in every arm but dense_her_n_step_5: the default learner's 5-step returns, which the
# hindsight buffer forms after relabelling, from the relabelled goal's rewards.
seeds: 10
reference: sparse_her
overrides: [collector.total_frames=200000, loss.n_steps=1, optim.ema=null, network.layer_norm=null,
            optim.lr_end=null]
arms:
  sparse_her: [goal=random, reward=sparse_band, replay_buffer=her]
  sparse: [goal=random, reward=sparse_band, replay_buffer=uniform]
  dense_her: [goal=random, reward=tangential, replay_buffer=her]
  dense: [goal=random, reward=tangential, replay_buffer=uniform]
  dense_her_n_step_5: [goal=random, reward=tangential, replay_buffer=her, loss.n_steps=5]
  fixed_her: [goal.in_observation=true, replay_buffer=her, reward=sparse_band]
  fixed: [goal.in_observation=true, reward=sparse_band]
