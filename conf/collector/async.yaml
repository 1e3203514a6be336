# The default. torchrl MultiAsyncCollector with one worker process: the worker
# steps the robots of the next batch while the learner updates on this one, so
# collection and updates use one core each. Before each batch the learner's
# weights (epsilon included) are copied into the worker's own copy of the
# policy while it waits (SnapshotAsyncCollector): batch k + 1 is collected
# with the weights after the updates on batch k - 1, one batch later than with
# collector=sync, and runs are reproducible.
defaults:
  - multi
  - _self_

kind: async
num_workers: 1
