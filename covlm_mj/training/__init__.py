"""Training runs: dataclass configs, the vectorised envs and model, callbacks, run directories, resume."""
