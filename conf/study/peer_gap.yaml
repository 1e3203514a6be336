# Why SB3's DQN, given our settings, reaches circling in fewer frames (issue 32, item 3):
# python -m circle_agent.study peer_gap. Each arm moves the default towards what SB3's DQN
# does and our learner does not: the Huber loss, no double DQN, and updates interleaved
# with collection (collector=sync: the batch is collected by the policy that the last
# updates left, where the default async collector acts with weights a batch old).
# Runs stop at their first circling evaluation.
seeds: 10
reference: default
overrides: [train.stop_when=circling]
arms:
  default: []
  huber: [loss.loss_function=smooth_l1]
  no_double: [loss=dqn]
  sync: [collector=sync]
  sb3_like: [loss=dqn, loss.loss_function=smooth_l1, collector=sync]
