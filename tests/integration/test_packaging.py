"""A non-editable install ships what the checkout has: every package and sub-package, and the
shipped scenes (pyproject.toml lists them; a new sub-package left out would install a
master that cannot import itself)."""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("sandframe", "master", "soil_fmu", "frame_fmu", "sandframe_common")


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
        # .c: the FMU shim; .AT2: the shipped scenes' records
        if p.suffix in (".py", ".toml", ".c", ".AT2") and "__pycache__" not in p.parts
    }
    assert expected - shipped == set()
    assert any(name.startswith("master/scenes/") and name.endswith(".toml") for name in shipped)


def test_installed_from_a_wheel_the_fmus_build_into_the_users_cache(tmp_path, monkeypatch):
    # site-packages is no place to build into (often read-only, shared by users); a checkout
    # keeps its fmus/
    from master.fmu.build import fmu_folder

    monkeypatch.setenv("SANDFRAME_CACHE", str(tmp_path / "cache"))
    site = tmp_path / "site-packages"
    (site / "master" / "fmu").mkdir(parents=True)
    assert fmu_folder(site) == tmp_path / "cache" / "fmus"
    checkout = tmp_path / "checkout"
    (checkout / "fmus").mkdir(parents=True)
    (checkout / "pyproject.toml").write_text("")
    assert fmu_folder(checkout) == checkout / "fmus"
