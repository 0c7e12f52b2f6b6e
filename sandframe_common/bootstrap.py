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
standard library only, and importable by any Python 3 (no annotation a Python older than the
building one cannot evaluate): a host may start another Python, and then this module is what
says so (:func:`require`).
"""

import hashlib
import os
import shutil
import sys
import tempfile
from pathlib import Path

PACKAGES = ("sandframe_common", "soil_fmu", "frame_fmu")


def cache_root():
    """sandframe's per-user cache folder: $SANDFRAME_CACHE or ~/.cache/sandframe. An empty
    SANDFRAME_CACHE is unset (it once meant the current folder: a shell's `SANDFRAME_CACHE=`
    filled the working tree with deposits and code copies)."""
    return Path(os.environ.get("SANDFRAME_CACHE") or Path.home() / ".cache" / "sandframe")


def _bundle_hash(resources, packages):
    h = hashlib.sha256()
    for pkg in packages:
        for f in sorted((resources / pkg).rglob("*.py")):
            h.update(str(f.relative_to(resources)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def use_bundle(resources):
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


def built_version(resources):
    """'3.11': the Python version that built the FMU (resources/sandframe_python.cfg), or None."""
    cfg = Path(resources) / "sandframe_python.cfg"
    try:
        for line in cfg.read_text().splitlines():
            if line.startswith("version="):
                return line.split("=", 1)[1].strip() or None
    except OSError:
        pass
    return None


def require(resources):
    """Refuse, with what to do, when the Python running the FMU cannot run it: one older than
    the Python that built it (its code uses that version's language), or one that lacks a
    package it needs (``resources/requirements.txt``: numpy with numba or scipy).

    The host may run another Python than the one that built the FMU (a Python host uses its
    own interpreter; a C host loads the python3 on PATH when the building one is gone):
    pythonfmu would report a syntax or type error, or only ``No module named 'numpy'``, from
    deep in the instantiation, so this names the versions, the interpreter, what it lacks and
    the command that installs it."""
    import importlib.util

    built = built_version(resources)
    running = "{}.{}".format(*sys.version_info[:2])  # noqa: UP032 - read by any Python 3
    here = f"Python {sys.version.split()[0]} at {sys.prefix}"
    if built and tuple(int(x) for x in built.split(".")[:2]) > tuple(sys.version_info[:2]):
        raise ImportError(
            f"this FMU was built with Python {built}, and its code needs Python {built} or later; the "
            f"Python that runs it is {here}: put Python {built}'s python3 on PATH, or set "
            "SANDFRAME_LIBPYTHON to its shared libpython (and SANDFRAME_PYTHON to its executable)"
        )
    req = Path(resources) / "requirements.txt"
    if not req.is_file():
        return
    lines = [ln.strip() for ln in req.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    names = [ln.split(">=")[0].split("==")[0].strip() for ln in lines]
    missing = [n for n in names if importlib.util.find_spec(n) is None]
    if missing:
        exe = sys.executable if sys.executable and os.path.exists(sys.executable) else None
        pip = f"{exe or os.path.join(sys.prefix, 'bin', 'python' + running)} -m pip install {' '.join(lines)}"
        other = (
            f" (this FMU was built with Python {built}; the host runs Python {running}, whose own "
            "packages it needs)"
            if built and built != running
            else ""
        )
        gone = ""
        if sys.executable and not exe:
            gone = f"; the Python that built the FMU ({sys.executable}) is gone"
        raise ImportError(
            f"this FMU needs {', '.join(missing)} in the Python that runs it, and that Python ({here}) "
            f"has not got them{other}{gone}: install them with `{pip}`, or run the host with the "
            "Python that built the FMU (resources/sandframe_python.cfg)"
        )
