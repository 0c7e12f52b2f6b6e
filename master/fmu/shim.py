"""Each FMU's Linux binary: a small C shim in front of pythonfmu's (``shim/fmu_shim.c``).

pythonfmu 0.7's binary does not link libpython, so only a Python host can load it; any other
host needed ``sandframe fmu-env`` (LD_PRELOAD of libpython, PYTHONHOME, PYTHONPATH). Linking
libpython is no answer: Debian's and conda's ``python3`` carry the runtime inside the
executable, and a Python host would then hold two. The shim links neither; at the first
fmi2Instantiate it loads Python only where the process has none, from the path this module
writes into ``resources/sandframe_python.cfg`` (the building interpreter's shared libpython,
and its executable, a venv's included, so that its site-packages are found), then loads
pythonfmu's binary - kept beside it as ``<Model>_pythonfmu.so``, with the exit fix - and
forwards every call. Where the machine has no C compiler, or the Python has no shared
libpython, the build says so once and leaves pythonfmu's binary in place (``fmu-env`` then).
"""

import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path

from sandframe_common.errors import warn

SOURCE = Path(__file__).resolve().parent / "shim" / "fmu_shim.c"
CONFIG = "resources/sandframe_python.cfg"
_said = set()  # the fallback is said once per process and reason


def inner_name(model_identifier: str) -> str:
    """File name of pythonfmu's binary beside the shim in binaries/linux64/."""
    return f"{model_identifier}_pythonfmu.so"


def libpython() -> Path | None:
    """The running interpreter's shared libpython, or None when it has none."""
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    soname = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY") or ""
    path = Path(libdir) / soname
    if not sysconfig.get_config_var("Py_ENABLE_SHARED") or ".so" not in soname:
        return None
    return path if path.is_file() else None


def config_text() -> str:
    """resources/sandframe_python.cfg: the Python a host without one should load."""
    lib = libpython()
    lines = [
        "# The Python this FMU was built with. A host without Python in its process loads",
        "# `libpython` and starts it as `executable` (a venv's finds its site-packages).",
        "# Override with $SANDFRAME_LIBPYTHON and $SANDFRAME_PYTHON.",
        f"version={sys.version_info.major}.{sys.version_info.minor}",
        f"executable={Path(sys.executable).absolute()}",
    ]
    if lib is not None:
        lines.append(f"libpython={lib}")
    return "\n".join(lines) + "\n"


def _say_once(reason: str, message: str) -> None:
    if reason not in _said:
        _said.add(reason)
        warn(message)


def compiler() -> str | None:
    """The system C compiler ($CC, cc or gcc), or None."""
    for name in (os.environ.get("CC"), "cc", "gcc"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def fmi_headers() -> Path:
    """The FMI 2.0 headers fmpy ships (fmi2Functions.h and its includes)."""
    import fmpy

    return Path(fmpy.__file__).resolve().parent / "c-code"


def compile_shim(model_identifier: str, out: Path) -> Path | None:
    """Compile the shim for one model into ``out``; None (said once) where it cannot be."""
    cc = compiler()
    if cc is None:
        _say_once(
            "cc",
            "no C compiler (cc, gcc or $CC) on this machine: the FMUs keep pythonfmu's Linux binary, "
            "which hosts other than Python load only with `sandframe fmu-env`",
        )
        return None
    cmd = [
        cc, "-shared", "-fPIC", "-O2", "-std=c11", "-Wall",
        f"-DPYTHONFMU_BINARY=\"{inner_name(model_identifier)}\"",
        f"-I{fmi_headers()}", str(SOURCE), "-o", str(out), "-ldl", "-lpthread",
    ]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        _say_once(
            "compile", f"compiling the FMU shim failed ({cc}); keeping pythonfmu's binary:\n{proc.stderr}"
        )
        return None
    return out


def install_shim(fmu: Path, model_identifier: str) -> bool:
    """Put the shim in front of pythonfmu's Linux binary in ``fmu``; False where it cannot."""
    from .binary import replace_members

    member = f"binaries/linux64/{model_identifier}.so"
    if libpython() is None:
        _say_once(
            "libpython",
            f"this Python ({sys.executable}) has no shared libpython: the FMUs keep pythonfmu's Linux "
            "binary (use a Python built with --enable-shared for hosts without Python)",
        )
    with tempfile.TemporaryDirectory(prefix="sandframe_shim_") as tmp:
        shim = compile_shim(model_identifier, Path(tmp) / "shim.so")
        if shim is None or libpython() is None:
            return False
        with zipfile.ZipFile(fmu) as zf:
            inner = zf.read(member)
        replace_members(
            fmu,
            {member: shim.read_bytes()},
            add={f"binaries/linux64/{inner_name(model_identifier)}": inner, CONFIG: config_text().encode()},
        )
    return True
