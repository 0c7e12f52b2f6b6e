"""Acceleration records: one reader (with line numbers in its errors) and one step mean,
for the soil's base and for a structure driven directly by the bedrock.

A record file has two columns, time [s] and acceleration [m/s2], separated by commas or
blanks; lines starting with '#' and one leading header line of text are skipped. Times
must be finite and strictly increasing; at least two samples.
"""

import os

import numpy as np

from .errors import ConfigError


def _bad(name: str, path, why: str) -> ConfigError:
    return ConfigError(f"{name} = {str(path)!r} is not allowed: {why}")


def read_record(path, name: str = "record_file") -> tuple[np.ndarray, np.ndarray]:
    """(time [s], acceleration [m/s2]) arrays of a two-column record file.

    Raises :class:`ConfigError` naming ``name``, the file and, for a bad sample, its line."""
    path = os.fspath(path)
    if not path:
        raise _bad(name, path, "expected the path of a two-column file (time [s], acceleration [m/s2])")
    if os.path.isdir(path):
        raise _bad(name, path, "it is a directory; expected a two-column file")
    try:
        with open(path, encoding="utf-8", errors="replace") as fh:
            lines = fh.readlines()
    except OSError as err:
        raise _bad(name, path, f"cannot be read ({err.strerror or err})") from err
    times, values = [], []
    seen_data = False
    for lineno, raw in enumerate(lines, start=1):
        text = raw.split("#", 1)[0].strip()
        if not text:
            continue
        fields = text.replace(",", " ").replace(";", " ").split()
        try:
            nums = [float(f) for f in fields]
        except ValueError:
            if not seen_data and not times:
                seen_data = True  # one header line of column names
                continue
            raise _bad(name, path, f"line {lineno} ({text[:40]!r}) is not two numbers") from None
        seen_data = True
        if len(nums) < 2:
            raise _bad(
                name, path, f"line {lineno} has {len(nums)} column; expected time [s], acceleration [m/s2]"
            )
        t, a = nums[0], nums[1]
        if not (np.isfinite(t) and np.isfinite(a)):
            raise _bad(
                name, path, f"line {lineno}: time {t!r} s, acceleration {a!r} m/s2: expected finite numbers"
            )
        if times and not t > times[-1]:
            what = "repeats" if t == times[-1] else "goes back from"
            raise _bad(
                name,
                path,
                f"line {lineno}: time {t!r} s {what} the previous {times[-1]!r} s; expected increasing times",
            )
        times.append(t)
        values.append(a)
    if len(times) < 2:
        raise _bad(
            name,
            path,
            f"it holds {len(times)} sample(s); expected at least 2 (time [s], acceleration [m/s2])",
        )
    return np.asarray(times), np.asarray(values)


def record_mean_acceleration(t_rec: np.ndarray, a_rec: np.ndarray, t0: float, t1: float) -> float:
    """Mean over [t0, t1] of the record's piecewise-linear acceleration (zero outside it) [m/s2]."""
    ts = np.concatenate([[t0], t_rec[(t_rec > t0) & (t_rec < t1)], [t1]])
    a = np.interp(ts, t_rec, a_rec, left=0.0, right=0.0)
    return float(np.sum(0.5 * (a[1:] + a[:-1]) * np.diff(ts)) / (t1 - t0))
