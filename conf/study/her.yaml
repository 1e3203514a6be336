# Goal-conditioned circles with and without hindsight replay (python -m circle_agent.study her).
# Training draws a circle per robot per episode (goal=random: R in [1, 5] m, centres inside
# the arena); success is the final policy on the four held-out circles of goal.held_out
# (results.csv: held_out_circling, 0-4), with the usual first circling of the 3 m evaluation
# circle beside it. The fixed 3 m task with the goal in the observation asks whether HER
# still helps, or costs, where its relabelling has little to do. Budget: goal_her's 400k.
seeds: 10
reference: sparse_her
overrides: [collector.total_frames=400000]
arms:
  sparse_her: [experiment=goal_her]
  sparse: [experiment=goal_her, replay_buffer=uniform]
  dense_her: [experiment=goal_dense, replay_buffer=her]
  dense: [experiment=goal_dense]
  fixed_her: [goal.in_observation=true, replay_buffer=her, reward=sparse_band]
  fixed: [goal.in_observation=true, reward=sparse_band]
