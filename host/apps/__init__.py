"""What runs on the twin or a robot for an operator: the mission, `--script`,
the tuners and the comparisons. Apps import link, console and sim; only
host/cli imports apps."""
