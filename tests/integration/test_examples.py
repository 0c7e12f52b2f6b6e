"""The example notebooks (scripts with # %% cells) run as a user runs them, each in a fresh
process in a scratch folder, and make the figure they promise."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = {
    "paper_example2.py": "paper_example2.png",  # the paper's 4000-grain deposit, 3 s
    "seeded_study.py": None,  # a local Dask cluster, 8 members
    "site_response.py": "site_response_profile.png",
}


@pytest.mark.slow  # the paper's example alone steps 3 s of a 4000-grain deposit (about 30 s cached)
@pytest.mark.parametrize("script", sorted(EXAMPLES))
def test_the_example_runs_as_a_user_runs_it(script, tmp_path):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / script)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=1200)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr
    figure = EXAMPLES[script]
    if figure:
        assert (tmp_path / figure).stat().st_size > 10_000
