"""Many runs: study members and their executor (Dask), accuracy ladders, the paper's tables, bench."""
