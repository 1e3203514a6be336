"""DQN from torchrl parts: Q network, loss, target update, exploration, replay, collectors."""
