"""Inside an FMU: run the Python packages the FMU carries, from a stable per-user folder.

An FMU built by ``sandframe build-fmus`` carries its physics packages in ``resources/``
(sandframe_common and soil_fmu or frame_fmu), so it runs where this project is not installed.
Hosts unzip an FMU into a fresh temporary folder each time; numba caches compiled kernels
beside their sources, so running from there would compile (10+ s) at every instantiation.
:func:`use_bundle` therefore copies the packages once to
``<cache>/code/<hash of their files>/`` (cache: $SANDFRAME_CACHE or ~/.cache/sandframe, the
deposit cache's folder) and puts that folder first on ``sys.path``: every later process, in
any host, imports the same files and finds numba's cache warm. The copy is atomic (a rename),
so two processes starting at once are safe. Copied into FMUs as ``sandframe_bootstrap.py``;
standard library only.
"""

import hashlib
import os
import shutil
import sys
import tempfile
from pathlib import Path

PACKAGES = ("sandframe_common", "soil_fmu", "frame_fmu")


def cache_root() -> Path:
    """sandframe's per-user cache folder: $SANDFRAME_CACHE or ~/.cache/sandframe."""
    return Path(os.environ.get("SANDFRAME_CACHE", Path.home() / ".cache" / "sandframe"))


def _bundle_hash(resources: Path, packages: list[str]) -> str:
    h = hashlib.sha256()
    for pkg in packages:
        for f in sorted((resources / pkg).rglob("*.py")):
            h.update(str(f.relative_to(resources)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def use_bundle(resources) -> Path | None:
    """Put the stable copy of the packages bundled in ``resources`` first on sys.path; returns
    its folder, or None when ``resources`` holds none (e.g. at build time).

    Never raises (it runs while the host instantiates the FMU, where an exception crashed the
    host): a cache folder that is read-only, cannot be created or fills up during the copy
    leaves no half copy, and the packages run from ``resources`` itself, said once on stderr
    (numba then compiles at every instantiation)."""
    resources = Path(resources)
    packages = [p for p in PACKAGES if (resources / p / "__init__.py").is_file()]
    if not packages:
        return None
    tmp = None
    try:
        dest = cache_root() / "code" / _bundle_hash(resources, packages)
        if not dest.is_dir():
            dest.parent.mkdir(parents=True, exist_ok=True)
            tmp = Path(tempfile.mkdtemp(prefix=".incoming-", dir=dest.parent))
            for pkg in packages:
                shutil.copytree(resources / pkg, tmp / pkg, ignore=shutil.ignore_patterns("__pycache__"))
            try:
                os.rename(tmp, dest)  # atomic; another process may have won the race
                tmp = None
            except OSError:
                if not dest.is_dir():
                    raise
    except (OSError, shutil.Error) as err:
        sys.stderr.write(
            f"sandframe: cannot keep the FMU's code in {cache_root()} ({err}); running it from the "
            "FMU's own folder, compiled anew each time (set SANDFRAME_CACHE to a writable folder)\n"
        )
        dest = resources
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    if str(dest) not in sys.path:
        sys.path.insert(0, str(dest))
    return dest


def require(resources) -> None:
    """Refuse, with what to do, when the Python running the FMU lacks a package it needs.

    ``resources/requirements.txt`` lists them (numpy with numba or scipy). The host may run
    another Python than the one that built the FMU (a Python host uses its own interpreter);
    pythonfmu would report only ``No module named 'numpy'`` from deep in the instantiation, so
    this names the interpreter, what it lacks and the command that installs it."""
    import importlib.util

    req = Path(resources) / "requirements.txt"
    if not req.is_file():
        return
    lines = [ln.strip() for ln in req.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    names = [ln.split(">=")[0].split("==")[0].strip() for ln in lines]
    missing = [n for n in names if importlib.util.find_spec(n) is None]
    if missing:
        version = sys.version.split()[0]
        raise ImportError(
            f"this FMU needs {', '.join(missing)} in the Python that runs it, and that Python "
            f"({sys.executable or 'embedded'}, Python {version}) has not got them: install them with "
            f"`{sys.executable or 'python'} -m pip install {' '.join(lines)}`, or run the host with "
            "the Python that built the FMU (resources/sandframe_python.cfg)"
        )
