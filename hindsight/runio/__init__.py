"""A run's input and output: the run directory and its lock, the progress logger,
checkpoints, plots, videos and the exit codes of failures."""
