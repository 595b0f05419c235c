"""Running experiments: the Ray Tune runner, its plans, archives and resource guard, and the command line."""
