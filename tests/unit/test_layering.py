"""The layering the project promises: physics cores free of FMI and plotting; the master's
co-simulation path free of the physics packages; lint clean."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def loaded_after(imports: str, watch) -> list[str]:
    code = f"import sys; {imports}; print(','.join(m for m in {tuple(watch)!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    return [m for m in out.stdout.strip().split(",") if m]


def test_physics_cores_import_no_fmi_or_plotting():
    cores = "import frame_fmu.model, soil_fmu.model, soil_fmu.packing"
    assert loaded_after(cores, ["fmpy", "pythonfmu", "matplotlib"]) == []


def test_cosim_master_imports_no_physics_package():
    master = "import master.cosim, master.component, master.scene, master.cli"
    assert loaded_after(master, ["frame_fmu", "soil_fmu"]) == []


@pytest.mark.skipif(
    shutil.which("ruff") is None and not (Path(sys.executable).parent / "ruff").exists(),
    reason="ruff not installed",
)
def test_ruff_clean():
    ruff = shutil.which("ruff") or str(Path(sys.executable).parent / "ruff")
    proc = subprocess.run([ruff, "check", "."], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout
