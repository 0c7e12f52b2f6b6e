"""The sandframe master: the CLI (master.cli) over cosim, fmu, output, analysis and studies."""
