"""A non-editable install ships what the checkout has: every package and sub-package, and the
shipped scenes (pyproject.toml lists them; a new sub-package left out would install a
master that cannot import itself)."""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("master", "soil_fmu", "frame_fmu", "sandframe_common")


def test_the_wheel_holds_every_module_and_scene_of_the_checkout(tmp_path):
    # Built from a clean copy: setuptools reuses a build/ folder, which would hide a package
    # that pyproject.toml no longer lists.
    src = tmp_path / "src"
    junk = shutil.ignore_patterns(
        ".git", ".venv", "build", "runs", "fmus", "docs", "*.egg-info", "__pycache__"
    )
    shutil.copytree(ROOT, src, ignore=junk)
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(tmp_path),
         str(src)],
        capture_output=True, text=True, cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    (wheel,) = tmp_path.glob("sandframe-*.whl")
    shipped = set(zipfile.ZipFile(wheel).namelist())
    expected = {
        str(p.relative_to(ROOT))
        for pkg in PACKAGES
        for p in (ROOT / pkg).rglob("*")
        if p.suffix in (".py", ".toml", ".c") and "__pycache__" not in p.parts  # .c: the FMU shim
    }
    assert expected - shipped == set()
    assert any(name.startswith("master/scenes/") and name.endswith(".toml") for name in shipped)
