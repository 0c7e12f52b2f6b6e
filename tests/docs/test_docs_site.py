"""The documentation site builds strictly: a warning (a broken link or anchor, a page left out
of the navigation, a docstring mkdocstrings cannot read) fails the build, and so this test."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

pytest.importorskip("mkdocs", reason="the docs extra is not installed: pip install -e '.[docs]'")


@pytest.mark.slow  # about 20 s: mkdocs and mkdocstrings read every page and the API's docstrings
def test_the_docs_site_builds_with_warnings_as_errors(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-4000:]
    site = tmp_path / "site"
    # the generated pages are there and hold what they are generated from
    params = (site / "guide" / "parameters" / "index.html").read_text()
    assert "storey_crack_depth_ratios" in params and "record_start_s" in params
    api = (site / "api" / "index.html").read_text()
    assert "load_scene" in api and "to_dataframe" in api
    assert (site / "changelog" / "index.html").is_file()
    shutil.rmtree(site)
