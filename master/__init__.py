"""The sandframe co-simulation master: scenes, FMU building, the fmpy stepping loop, CLI."""
