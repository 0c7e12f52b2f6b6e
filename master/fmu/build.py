"""Build the project's FMUs with pythonfmu into ``fmus/``.

Each slave script is copied under a unique module name before building: under
fmpy both FMUs share one interpreter and ``sys.modules``, and two modules both
called ``slave`` would collide. Each FMU carries our packages it needs in ``resources/``
(see sandframe_common/bootstrap.py) and lists only public packages in requirements.txt, so
a host needs numpy, scipy/numba and pythonfmu's runtime, not this project.
"""

import importlib.util
import json
import shutil
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from sandframe_common.bootstrap import cache_root
from sandframe_common.errors import SetupError


def fmu_folder(root: Path) -> Path:
    """Where the FMUs are built for the code under ``root`` (the folder holding ``master/``):
    the checkout's fmus/ when it is a checkout (an editable install); installed from a wheel,
    the user's cache (``$SANDFRAME_CACHE/fmus`` or ``~/.cache/sandframe/fmus``), never
    site-packages."""
    root = Path(root)
    if (root / "pyproject.toml").is_file() and (root / "fmus").is_dir():
        return root / "fmus"
    return cache_root() / "fmus"


FMU_DIR = fmu_folder(Path(__file__).resolve().parents[2])


@dataclass(frozen=True)
class FmuSpec:
    """One of our FMUs: model name, its package and the unique module name of its slave script."""

    model_name: str  # the Fmi2Slave class name = modelIdentifier
    package: str  # physics package holding slave.py
    module_name: str  # unique module name inside the FMU


FRAME = FmuSpec("CrackedFrame", "frame_fmu", "sandframe_frame_slave")
# What each FMU carries in resources/ (our packages) and asks the host for (requirements.txt).
BUNDLED = {"frame_fmu": ("sandframe_common", "frame_fmu"), "soil_fmu": ("sandframe_common", "soil_fmu")}
REQUIRED = {"frame_fmu": ("numpy", "scipy"), "soil_fmu": ("numpy", "numba")}
SOIL = FmuSpec("SoilDeposit", "soil_fmu", "sandframe_soil_slave")
SPECS = {spec.model_name: spec for spec in (FRAME, SOIL)}
BUILD_STEPS = ("build.py", "units.py", "binary.py", "shim.py", "shim/fmu_shim.c")


def package_dir(package: str) -> Path:
    """Folder of an installed package of ours (refused with the fix when it is missing)."""
    spec = importlib.util.find_spec(package)
    if spec is None or spec.origin is None:
        raise ModuleNotFoundError(f"package {package!r} is not installed: run `pip install -e .`")
    return Path(spec.origin).parent


def fmu_path(spec: FmuSpec, fmu_dir: Path = FMU_DIR, suffix: str = "") -> Path:
    """Where an FMU is built: ``fmu_dir/<ModelName><suffix>.fmu``."""
    return Path(fmu_dir) / f"{spec.model_name}{suffix}.fmu"


def is_stale(spec: FmuSpec, fmu_file: Path) -> bool:
    """True if the FMU is missing or older than any source of its package."""
    if not fmu_file.exists():
        return True
    built = fmu_file.stat().st_mtime
    sources = [p for pkg in BUNDLED[spec.package] for p in package_dir(pkg).glob("*.py")]
    here = Path(__file__).resolve().parent
    sources += [here / name for name in BUILD_STEPS]  # a changed build step rebuilds too
    return any(p.stat().st_mtime > built for p in sources)


def requirements_text(package: str) -> str:
    """Public packages only: our own code travels inside the FMU (resources/)."""
    from importlib.metadata import PackageNotFoundError, version

    lines = []
    for dist in REQUIRED[package]:
        try:
            lines.append(f"{dist}>={version(dist)}")
        except PackageNotFoundError:
            lines.append(dist)
    return "\n".join(lines) + "\n"


def build_fmu(spec: FmuSpec, dest: Path | None = None, layout: dict | None = None) -> Path:
    """Build one FMU in a fresh interpreter and check that it holds its binary.

    A fresh process, because once an FMU has run in this one, ``pythonfmu`` in sys.modules
    may be the copy from that FMU's (since deleted) unzip folder, and building with it
    silently leaves the binaries and the pythonfmu sources out of the new FMU (seen here).
    """
    import subprocess
    import zipfile

    dest = Path(dest) if dest is not None else fmu_path(spec)
    proc = subprocess.run(
        [sys.executable, "-m", "master.fmu.build", spec.model_name, str(dest), json.dumps(layout or {})],
        capture_output=True,
        text=True,
    )
    if proc.returncode != 0:
        raise SetupError(f"building {spec.model_name} failed:\n{proc.stdout}{proc.stderr}")
    with zipfile.ZipFile(dest) as zf:
        names = set(zf.namelist())
    needed = f"binaries/linux64/{spec.model_name}.so"
    if needed not in names or "resources/pythonfmu/fmi2slave.py" not in names:
        raise SetupError(f"built {dest} lacks {needed} or the pythonfmu sources")
    from .binary import fix_exit_fault
    from .shim import install_shim
    from .units import add_units

    add_units(dest)  # units the FMI way (pythonfmu 0.7 cannot declare them)
    fix_exit_fault(dest)  # pythonfmu 0.7's Linux binary frees its state twice at exit
    install_shim(dest, spec.model_name)  # loads Python where the host has none (shim.py)
    return dest


def _build_here(spec: FmuSpec, dest: Path, layout: dict | None = None) -> Path:
    """Build one FMU in this process; ``layout`` goes to resources/<package-layout>.json."""
    from pythonfmu.builder import FmuBuilder

    dest = Path(dest) if dest is not None else fmu_path(spec)
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="sandframe_build_") as tmp:
        tmp = Path(tmp)
        script = tmp / f"{spec.module_name}.py"
        shutil.copy2(package_dir(spec.package) / "slave.py", script)
        extra = []
        if layout:
            layout_file = tmp / f"{spec.package.split('_')[0]}_layout.json"
            layout_file.write_text(json.dumps(layout))
            extra.append(layout_file)
        req = tmp / "requirements.txt"
        req.write_text(requirements_text(spec.package))
        extra.append(req)
        bundle = tmp / "bundle"
        for pkg in BUNDLED[spec.package]:
            skip = shutil.ignore_patterns("__pycache__", "*.pyc")
            shutil.copytree(package_dir(pkg), bundle / pkg, ignore=skip)
            extra.append(bundle / pkg)
        boot = tmp / "sandframe_bootstrap.py"
        shutil.copy2(package_dir("sandframe_common") / "bootstrap.py", boot)
        extra.append(boot)
        try:
            # Both slaves implement the whole state (sandframe_common.fmi_slave): advertise it.
            FmuBuilder.build_FMU(
                script, dest=dest, project_files=extra, canGetAndSetFMUstate=True, canSerializeFMUstate=True
            )
        finally:
            # The builder imports the script by module name; drop it so a rebuild re-reads it.
            sys.modules.pop(spec.module_name, None)
            if str(tmp) in sys.path:
                sys.path.remove(str(tmp))
    return dest


def ensure_fmu(spec: FmuSpec, fmu_dir: Path = FMU_DIR, force: bool = False) -> Path:
    """Path of an up-to-date FMU, building it if missing or older than its sources."""
    path = fmu_path(spec, fmu_dir)
    if force or is_stale(spec, path):
        build_fmu(spec, path)
    return path


if __name__ == "__main__":
    _build_here(SPECS[sys.argv[1]], Path(sys.argv[2]), json.loads(sys.argv[3]) if len(sys.argv) > 3 else None)
