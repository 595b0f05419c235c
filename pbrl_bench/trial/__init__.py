"""The life of a trial: the loop that composes the experiment's parts, in this process or with
the strategy sealed."""
