"""Running experiments: the plugin registry, the Ray Tune runner and the command line."""
