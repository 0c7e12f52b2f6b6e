"""A scene run: scene -> frozen plan, FMU components behind fmpy, the stepping loop, the
monolithic reference, bedrock, checkpoints, Ctrl-C, progress, SSP export."""
