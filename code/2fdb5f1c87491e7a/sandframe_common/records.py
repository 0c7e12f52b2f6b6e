"""Acceleration records: one reader (with line numbers in its errors) and one step mean,
for the soil's base and for a structure driven directly by the bedrock.

Two formats:

- **PEER NGA ``.AT2``** (recognised by its header, whatever the file is called): four header
  lines, the fourth giving NPTS and DT (``NPTS=  3930, DT=   .0100 SEC`` or the older
  ``3930  .0100  NPTS, DT``), then NPTS accelerations in g, several per line. Sample k is at
  t = k DT.
- **Two columns**, time and acceleration, separated by commas or blanks; lines starting with
  '#' are skipped, and one leading header line of text may name the units in brackets
  (``time [s], acceleration [g]``; accelerations in m/s2, g, cm/s2 or gal, mm/s2; times in
  s or ms). Without units: s and m/s2. Times must be finite and strictly increasing.

Then, if asked, a time window [start_s, end_s] is cut out (its first sample becomes t = 0)
and the accelerations are multiplied by a scale factor. At least two samples remain.
"""

import os
import re

import numpy as np

from .errors import ConfigError

G = 9.80665  # standard gravity [m/s2]: records in g
ACC_UNITS = {"m/s2": 1.0, "m/s^2": 1.0, "m/s**2": 1.0, "g": G, "cm/s2": 0.01, "cm/s^2": 0.01, "gal": 0.01,
             "mm/s2": 0.001, "mm/s^2": 0.001}  # fmt: skip
TIME_UNITS = {"s": 1.0, "ms": 0.001}
_NPTS_DT = (
    re.compile(r"NPTS\s*=\s*(\d+)\s*,?\s*DT\s*=\s*([0-9.eE+-]+)", re.I),
    re.compile(r"^\s*(\d+)\s+([0-9.eE+-]+)\s+NPTS\s*,\s*DT", re.I),
)


def _bad(name: str, path, why: str) -> ConfigError:
    return ConfigError(f"{name} = {str(path)!r} is not allowed: {why}")


def _lines(path, name):
    path = os.fspath(path)
    if not path:
        raise _bad(name, path, "expected the path of a record file (.AT2, or two columns time, acceleration)")
    if os.path.isdir(path):
        raise _bad(name, path, "it is a directory; expected a record file")
    try:
        # utf-8-sig: a byte-order mark (spreadsheets write one) is not part of the first line
        with open(path, encoding="utf-8-sig", errors="replace") as fh:
            return path, fh.readlines()
    except OSError as err:
        raise _bad(name, path, f"cannot be read ({err.strerror or err})") from err


def _at2_header(lines, name="record_file", path="") -> tuple[int, float] | None:
    """(NPTS, DT) from an AT2 header's fourth line; None for a file that is not an AT2. A
    fourth line that names NPTS but whose numbers do not read is refused naming that line."""
    if len(lines) < 4:
        return None
    for pattern in _NPTS_DT:
        m = pattern.search(lines[3])
        if m:
            try:
                npts, dt = int(m.group(1)), float(m.group(2))
            except ValueError:
                break
            if npts >= 2 and np.isfinite(dt) and dt > 0:
                return npts, dt
            break
    if "NPTS" in lines[3].upper():
        raise _bad(
            name, path, f"line 4 ({lines[3].strip()!r}) is a PEER AT2 header whose NPTS and DT do not read: "
            "expected e.g. 'NPTS=  3930, DT=   .0100 SEC' with NPTS >= 2 and DT > 0 [s]",
        )  # fmt: skip
    return None


def _read_at2(path, lines, name, npts: int, dt: float):
    if not (npts >= 2 and np.isfinite(dt) and dt > 0):
        raise _bad(name, path, f"line 4: NPTS = {npts}, DT = {dt!r} s: expected NPTS >= 2 and DT > 0")
    values = []
    for lineno, raw in enumerate(lines[4:], start=5):
        for field in raw.replace(",", " ").split():
            try:
                v = float(field)
            except ValueError:
                raise _bad(
                    name, path, f"line {lineno} ({raw.strip()[:40]!r}) holds {field!r}, not a number"
                ) from None
            if not np.isfinite(v):
                raise _bad(name, path, f"line {lineno}: acceleration {v!r} g: expected finite numbers")
            values.append(v)
    if len(values) != npts:
        raise _bad(
            name, path, f"it holds {len(values)} accelerations but its header (line 4) says NPTS = {npts}"
        )
    return np.arange(npts) * dt, np.asarray(values) * G


def _units(header: str, name, path, lineno):
    found = re.findall(r"\[([^\]]+)\]", header)
    if len(found) < 2:
        return 1.0, 1.0
    t_unit, a_unit = found[0].strip().lower(), found[1].strip().lower()
    if t_unit not in TIME_UNITS or a_unit not in ACC_UNITS:
        raise _bad(
            name, path, f"line {lineno}: units [{found[0]}], [{found[1]}]: expected time in "
            f"{', '.join(TIME_UNITS)} and acceleration in {', '.join(ACC_UNITS)}",
        )  # fmt: skip
    return TIME_UNITS[t_unit], ACC_UNITS[a_unit]


def _read_columns(path, lines, name):
    times, values = [], []
    seen_data = False
    t_scale = a_scale = 1.0
    for lineno, raw in enumerate(lines, start=1):
        text = raw.split("#", 1)[0].strip()
        if not text:
            continue
        fields = text.replace(",", " ").replace(";", " ").split()
        try:
            nums = [float(f) for f in fields]
        except ValueError:
            if not seen_data and not times:
                seen_data = True  # one header line of column names (and units)
                t_scale, a_scale = _units(text, name, path, lineno)
                continue
            raise _bad(name, path, f"line {lineno} ({text[:40]!r}) is not two numbers") from None
        seen_data = True
        if len(nums) < 2:
            raise _bad(
                name, path, f"line {lineno} has {len(nums)} column; expected time [s], acceleration [m/s2]"
            )
        t, a = nums[0] * t_scale, nums[1] * a_scale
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
    return np.asarray(times), np.asarray(values)


def read_record(path, name: str = "record_file", scale: float = 1.0, start_s: float = 0.0,
                end_s: float = 0.0, taper_s: float = 0.0,
                baseline: bool = False) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """(time [s], acceleration [m/s2]) arrays of a record file (.AT2 or two columns), its
    window [start_s, end_s] (end_s = 0: to the end; the window's first sample becomes t = 0)
    times ``scale``; then, as asked, a cosine taper of ``taper_s`` at each end of the window (the
    acceleration starts and ends at 0) and a baseline correction (:func:`baseline_corrected`:
    the drift a window's integration from rest builds up, removed).

    Raises :class:`ConfigError` naming ``name``, the file and, for a bad sample, its line."""
    t, a = _read_window(path, name, scale, start_s, end_s)
    if not (np.isfinite(taper_s) and 0.0 <= taper_s <= 0.5 * (t[-1] - t[0])):
        raise ConfigError(
            f"record_taper_s = {taper_s!r} is not allowed: expected 0 <= record_taper_s <= half the "
            f"record's window ({0.5 * (t[-1] - t[0]):.4g} s)"
        )
    if taper_s > 0.0:
        a = a * end_taper(t, taper_s)
    if baseline:
        a = baseline_corrected(t, a)
    return t, a


def end_taper(t: np.ndarray, taper_s: float) -> np.ndarray:
    """A window rising as (1 - cos) / 2 over ``taper_s`` at the start and falling so at the end."""
    rise = np.clip((t - t[0]) / taper_s, 0.0, 1.0)
    fall = np.clip((t[-1] - t) / taper_s, 0.0, 1.0)
    return 0.25 * (1.0 - np.cos(np.pi * rise)) * (1.0 - np.cos(np.pi * fall))


def integrate_from_rest(t: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(velocity [m/s], displacement [m]) of an acceleration from rest, linear between samples
    (the base integrates a record so)."""
    dt = np.diff(t)
    v = np.concatenate([[0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * dt)])
    d = np.concatenate([[0.0], np.cumsum(v[:-1] * dt + (a[:-1] / 3.0 + a[1:] / 6.0) * dt * dt)])
    return v, d


def baseline_corrected(t: np.ndarray, a: np.ndarray) -> np.ndarray:
    """The acceleration less the polynomial c0 + c1 t + c2 t^2 + c3 t^3 whose displacement from
    rest fits the window's displacement from rest best (least squares). A window whose ground
    moved at its start drifts from rest as -v0 t; the correction takes about 95 % of that drift
    out (what is left, about 4 % of v0 times the window, lies near its start: the base gains
    the ground's velocity there), and the base still starts at rest, where an initial velocity
    would be an impulsive start."""
    _, d = integrate_from_rest(t, a)
    span = max(float(t[-1] - t[0]), 1e-300)
    tau = (t - t[0]) / span
    # the displacement from rest of tau^k is tau^(k+2) / ((k+1)(k+2)) (in units of span^2)
    basis = np.vstack([tau ** (k + 2) / ((k + 1) * (k + 2)) for k in range(4)]).T
    c = np.linalg.lstsq(basis, d / span**2, rcond=None)[0]
    return a - sum(c[k] * tau**k for k in range(4))


def window_drift(path, name: str = "record_file", scale: float = 1.0, start_s: float = 0.0,
                 end_s: float = 0.0, taper_s: float = 0.0, baseline: bool = False) -> dict:  # fmt: skip
    """What a window [start_s, end_s] does to the base: the ground's velocity at the window's
    start (the record integrated from its own start), and the peak displacement of the base
    driven from rest by the window as the run takes it (tapered, baseline-corrected as asked)
    against the ground's own peak over the same span."""
    t_all, a_all = _read_window(path, name, scale, 0.0, 0.0)
    v_all, d_all = integrate_from_rest(t_all, a_all)
    t, a = read_record(path, name, scale, start_s, end_s, taper_s=taper_s, baseline=baseline)
    _, d_win = integrate_from_rest(t, a)
    span = (t_all >= start_s - 1e-12) & ((t_all <= end_s + 1e-12) if end_s > 0.0 else True)
    return {
        "ground_velocity_at_start_m_s": float(np.interp(start_s, t_all, v_all)),
        "base_peak_displacement_m": float(np.max(np.abs(d_win))),
        "ground_peak_displacement_m": float(np.max(np.abs(d_all[span]))) if span.any() else 0.0,
    }


def _read_window(path, name, scale, start_s, end_s) -> tuple[np.ndarray, np.ndarray]:
    """The record's window times ``scale`` (see :func:`read_record`)."""
    if not (np.isfinite(scale) and scale != 0.0):
        raise ConfigError(f"record_scale = {scale!r} is not allowed: expected a finite, non-zero factor")
    if not (
        np.isfinite(start_s) and start_s >= 0.0 and np.isfinite(end_s) and (end_s == 0.0 or end_s > start_s)
    ):
        raise ConfigError(
            f"record window [{start_s!r}, {end_s!r}] s is not allowed: expected 0 <= record_start_s < "
            "record_end_s (record_end_s = 0: to the end)"
        )
    path, lines = _lines(path, name)
    header = _at2_header(lines, name, path)
    t, a = _read_at2(path, lines, name, *header) if header else _read_columns(path, lines, name)
    if start_s > 0.0 or end_s > 0.0:
        keep = (t >= start_s - 1e-12) & ((t <= end_s + 1e-12) if end_s > 0.0 else True)
        t, a = t[keep], a[keep]
        if t.size:
            t = t - t[0]
    if len(t) < 2:
        raise _bad(
            name,
            path,
            f"it holds {len(t)} sample(s)"
            + (" in the window" if start_s > 0.0 or end_s > 0.0 else "")
            + "; expected at least 2 (time [s], acceleration [m/s2])",
        )
    return t, a * scale


def check_coverage(
    t_rec, end_s: float, name: str = "record_file", pad: bool = False, start_s: float = 0.0
) -> None:
    """Refuse a record that does not cover the run [start_s, end_s] [s] (a run past its end, or
    one whose first sample comes after the run starts, would be driven by zero motion while
    reporting complete), naming both spans; ``pad`` (record_pad = true) accepts zero outside."""
    if pad or len(t_rec) == 0:
        return
    t0, t1 = float(t_rec[0]), float(t_rec[-1])
    tol = 1e-9 * max(1.0, abs(end_s))
    if t0 > start_s + tol or t1 < end_s - tol:
        hint = (
            f"; to start the run at the record's {t0:g} s, set record_start_s = {t0:g}"
            if t0 > start_s + tol
            else ""
        )
        raise ConfigError(
            f"{name}: the record covers t = {t0:g} .. {t1:g} s but the run needs {start_s:g} .. {end_s:g} s: "
            f"expected a record that covers the run (or record_pad = true for zero acceleration outside "
            f"it){hint}"
        )


def record_mean_acceleration(t_rec: np.ndarray, a_rec: np.ndarray, t0: float, t1: float) -> float:
    """Mean over [t0, t1] of the record's piecewise-linear acceleration (zero outside it) [m/s2]."""
    ts = np.concatenate([[t0], t_rec[(t_rec > t0) & (t_rec < t1)], [t1]])
    a = np.interp(ts, t_rec, a_rec, left=0.0, right=0.0)
    return float(np.sum(0.5 * (a[1:] + a[:-1]) * np.diff(ts)) / (t1 - t0))
