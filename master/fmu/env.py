"""The environment a non-Python FMI host needs to run our FMUs.

pythonfmu 0.7 binaries do not link libpython: inside a Python host they use the running
interpreter; any other process must preload the interpreter's shared library, and point
PYTHONHOME at its installation and PYTHONPATH at the public packages the slaves import
(numpy, scipy, numba). Our own packages and pythonfmu's Python side travel inside each FMU
(resources/), so this project is not on the path: an FMU runs where it was never installed.
"""

import os
import site
import sys
import sysconfig
from pathlib import Path

from sandframe_common.errors import SetupError


def environment() -> dict[str, str]:
    """LD_PRELOAD, PYTHONHOME and PYTHONPATH that a non-Python host needs for our FMUs."""
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    soname = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY") or ""
    libpython = Path(libdir) / soname
    if not sysconfig.get_config_var("Py_ENABLE_SHARED") or not libpython.exists():
        raise SetupError(
            f"this Python ({sys.executable}) has no shared libpython ({libpython}); a non-Python "
            "host cannot run pythonfmu FMUs with it: use a Python built with --enable-shared"
        )
    paths = [p for p in site.getsitepackages() if Path(p).exists()]
    return {
        "LD_PRELOAD": str(libpython),
        "PYTHONHOME": sys.base_prefix,
        "PYTHONPATH": os.pathsep.join(dict.fromkeys(paths)),
    }


def shell_lines(env: dict[str, str]) -> str:
    """The environment as ``export`` lines for a POSIX shell."""
    import shlex

    return "\n".join(f"export {k}={shlex.quote(v)}" for k, v in env.items())
