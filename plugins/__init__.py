"""First-party pbrl-bench plugins, registered through the ``pbrl_bench`` entry points."""
