"""Running experiments: the trainer and its loop, checkpoints, resume, loggers, sweeps,
the CLIs' glue, and the root config (composition, registration, validation)."""
