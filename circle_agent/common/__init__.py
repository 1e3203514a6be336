"""What every wing shares: config errors and the option registries of the config groups."""
