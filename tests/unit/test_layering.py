"""The layering the project promises: physics cores free of FMI and plotting; the master's
co-simulation path free of the physics packages; lint clean."""

import ast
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


def imported_modules(path: Path) -> set[str]:
    """Every module a file imports, at its top or inside a function (read from the AST)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


def test_no_layer_imports_what_it_must_not_even_inside_functions():
    cores = [*ROOT.glob("soil_fmu/*.py"), *ROOT.glob("frame_fmu/*.py"), *ROOT.glob("sandframe_common/*.py")]
    adapters = {"slave.py", "fmi_slave.py"}  # the pythonfmu adapters, by design
    for path in cores:
        if path.name in adapters:
            continue
        bad = imported_modules(path) & {"fmpy", "pythonfmu", "matplotlib", "master"}
        assert not bad, f"{path.relative_to(ROOT)} imports {bad}"
    # The co-simulation side of the master knows the FMUs only through FMI.
    for name in ("cosim.py", "component.py", "recorder.py", "plots.py", "build.py"):
        bad = imported_modules(ROOT / "master" / name) & {"soil_fmu", "frame_fmu"}
        assert not bad, f"master/{name} imports {bad}"


@pytest.mark.skipif(
    shutil.which("ruff") is None and not (Path(sys.executable).parent / "ruff").exists(),
    reason="ruff not installed",
)
def test_ruff_clean():
    ruff = shutil.which("ruff") or str(Path(sys.executable).parent / "ruff")
    proc = subprocess.run([ruff, "check", "."], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout
