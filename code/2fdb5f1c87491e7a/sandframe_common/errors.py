"""sandframe's typed errors, and input checks that name the parameter, its value and what is
allowed.

Every failure a user can cause or meet is one of these (the CLI turns them into one line and
an exit code, never a traceback):

- :class:`ConfigError` (a ``ValueError``): an input - a parameter, a scene, a file, a flag -
  is not allowed; the message names the thing, the value and what is allowed. Exit 2.
- :class:`SimulationError`: a run could not go on - an instability, a non-finite response, a
  refused FMU call, a deposit that did not settle. Exit 1.
- :class:`SetupError`: this machine cannot do what was asked - no C compiler, a Python without
  a shared libpython, a build that failed. Exit 1.
"""

import math
import sys
import warnings


class SandframeError(Exception):
    """Base of sandframe's own errors: the message is complete and meant for the user."""


class ConfigError(SandframeError, ValueError):
    """A parameter is outside its allowed range.

    The message always names the parameter, the value given and the range.
    """


class SimulationError(SandframeError, RuntimeError):
    """A simulation could not continue (instability, non-finite response, refused step)."""


class SetupError(SandframeError, RuntimeError):
    """The machine or the environment cannot do what was asked (a build, a host set-up)."""


class SandframeWarning(UserWarning):
    """A warning of sandframe's (a damaged cache entry, an input above Nyquist, ...)."""


def warn(message: str) -> None:
    """The one route for warnings a user should read: Python's warnings, so a host or a test
    can filter or record them; the CLI prints them as 'sandframe: warning: ...'."""
    warnings.warn(message, SandframeWarning, stacklevel=2)


def format_warnings_for_the_command_line() -> None:
    """Print sandframe's warnings as one line, 'sandframe: warning: ...' (the CLI calls this;
    a library user or an FMU host keeps Python's own format and filters)."""
    default = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, SandframeWarning):
            print(f"sandframe: warning: {message}", file=file or sys.stderr)
        else:
            default(message, category, filename, lineno, file, line)

    warnings.showwarning = show


def require(name: str, value, allowed: str, ok: bool) -> None:
    """Raise :class:`ConfigError` unless ``ok``; ``allowed`` describes the valid range."""
    if not ok:
        raise ConfigError(f"{name} = {value!r} is not allowed: expected {allowed}")


def finite(value) -> bool:
    """Whether ``value`` converts to a finite float."""
    try:
        return math.isfinite(float(value))
    except (TypeError, ValueError, OverflowError):
        return False


def require_positive(name: str, value) -> None:
    """Refuse anything but a finite number > 0, naming ``name``."""
    require(name, value, "a finite number > 0", finite(value) and float(value) > 0.0)


def require_nonnegative(name: str, value) -> None:
    """Refuse anything but a finite number >= 0, naming ``name``."""
    require(name, value, "a finite number >= 0", finite(value) and float(value) >= 0.0)


def require_range(
    name: str, value, lo: float, hi: float, unit: str = "", lo_open=False, hi_open=False
) -> None:
    """``value`` finite and within [lo, hi] (open ends as asked); the message gives the interval."""
    left, right = ("(" if lo_open else "["), (")" if hi_open else "]")
    ok = finite(value) and (lo < float(value) if lo_open else lo <= float(value))
    ok = ok and (float(value) < hi if hi_open else float(value) <= hi)
    require(name, value, f"a finite number in {left}{lo:g}, {hi:g}{right}{' ' + unit if unit else ''}", ok)


def require_int_range(name: str, value, lo: int, hi: int) -> None:
    """Refuse anything but an integer in [lo, hi], naming ``name``."""
    ok = isinstance(value, int) and not isinstance(value, bool) and lo <= value <= hi
    require(name, value, f"an integer in [{lo}, {hi}]", ok)
