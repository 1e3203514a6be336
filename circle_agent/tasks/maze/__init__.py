"""The talk's mazes (1-D and 5 x 5) as a task: TorchRL envs, the optimal-route metric."""
