# Fewer frames to the first circling evaluation (issue 17's main lever): the default config
# and one candidate change at a time (python -m circle_agent.study frames). Each arm is
# compared with the default by IQM frames to circling and the probability of improvement;
# a default changes only on a 10-seed comparison. Runs stop at their first circling
# evaluation.
seeds: 10
reference: default
overrides: [train.stop_when=circling]
arms:
  default: []
  n_step_3: [loss.n_steps=3]                             # 3-step returns (MultiStepTransform)
  anneal_25k: [exploration.annealing_frames=25000]       # epsilon 1 -> 0.05 in 25k frames, not 50k
  n_step_5: [loss.n_steps=5]
  eval_2500: [eval.interval=2500]                        # evaluations twice as often
  prioritized: [replay_buffer=prioritized]               # proportional prioritized replay
  tau_0.05: [loss.tau=0.05]                              # faster soft target updates
