"""What a run leaves: the run folder (written and read back) and the plots (data in, PNG out)."""
