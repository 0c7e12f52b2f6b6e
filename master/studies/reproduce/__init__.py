"""``sandframe reproduce``: the paper's examples and a table against its reported trends.

One soil run per sand preset drives, through the same surface signal, the four-storey frame
intact and damaged (a/h = 0.6) and the 3 m column over an a/h sweep; one run without soil
drives the frames with the bedrock motion (accelerogram 1). What our physics gives is
reported as it is, with the natural frequencies next to the 20 Hz excitation that explain it.

Every row twice: over the whole run (what the paper's peaks are) and over the steady window
[steady_from_s, end] (default: the second half of the run), where the start's transient - the
paper's impulsive start launches the surface grains - has decayed. ``ramp_cycles`` > 0 starts
the bedrock with a cosine ramp instead.

Its parts: :mod:`.scenario` (the runs, from the shipped example scenes), :mod:`.metrics` (each
row's numbers, over seeds with CIs), :mod:`.tables` (Markdown and JSON, merging seeded tables),
:mod:`.runner` (running them, keeping finished runs).
"""

from .horizontal import reproduce_horizontal, table_x
from .runner import load_run, machine, reproduce, reproduce_seeds, run_file, save_run
from .scenario import COLUMN_RATIOS, PAPER, PRESETS, TOP, paper_soil, plan, structures
from .tables import merge_seed_tables, read_seed_table, seeds_table, table, write_seed_table

__all__ = [
    "COLUMN_RATIOS", "PAPER", "PRESETS", "TOP", "load_run", "machine", "merge_seed_tables", "paper_soil",
    "plan", "read_seed_table", "reproduce", "reproduce_seeds", "run_file", "save_run", "seeds_table",
    "structures", "table", "table_x", "reproduce_horizontal", "write_seed_table",
]  # fmt: skip
