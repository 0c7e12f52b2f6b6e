"""Broadband base motions for identifying a deposit: band-limited white noise and a log sweep.

A shaking-table test of a soil column drives it with a broadband signal, so that the transfer
function surface/base is measured at every frequency of the band at once; a 20 Hz sine
measures it at 20 Hz alone (elsewhere the coherence is noise). Both kinds here are generated
as a record - samples ``sample_step_s`` apart, linear between them - and then drive the base
exactly as a recorded accelerogram does (a step's mean acceleration, integrated by the base),
so the displacement and velocity are the acceleration's own integrals. Each signal

- starts and ends at rest: cosine tapers at both ends (``taper_s``), then the multiple of the
  taper window that makes the integral of the acceleration zero is removed, so the base
  velocity returns to 0 at the end (no drift of a table that has to stop);
- is deterministic: white noise from its ``seed`` (numpy's PCG64), the sweep from its band.

white_noise: Gaussian, flat spectrum in [band_low_hz, band_high_hz] and nothing outside
(built in the frequency domain), scaled to the RMS ``amplitude`` [m/s2] over its
full-amplitude part. sweep: a(t) = A w(t) sin(2 pi f0 L (exp(t / L) - 1)), L = T / ln(f1 / f0),
the instantaneous frequency f0 exp(t / L) rising from f0 to f1 over T; ``amplitude`` is its
peak [m/s2].
"""

import math

import numpy as np

BROADBAND_KINDS = ("white_noise", "sweep")
RECORD_KINDS = ("record",) + BROADBAND_KINDS  # driven by samples: a step's mean acceleration
MAX_SIGNAL_DURATION_S = 3600.0
DEFAULT_BAND_HZ = (5.0, 100.0)  # band_low_hz, band_high_hz when a broadband motion names none


def sample_step_s(band_high_hz: float) -> float:
    """Sample spacing of a generated signal [s]: 40 samples per period of its highest frequency,
    at most 0.1 ms."""
    return min(1e-4, 1.0 / (40.0 * band_high_hz))


def taper_s(duration_s: float, band_low_hz: float) -> float:
    """Length of each end's cosine taper [s]: two periods of the lowest frequency, at most a
    tenth of the signal."""
    return min(0.1 * duration_s, 2.0 / band_low_hz)


def _window(t: np.ndarray, duration_s: float, ramp_s: float) -> np.ndarray:
    w = np.ones_like(t)
    up, down = t < ramp_s, t > duration_s - ramp_s
    w[up] = 0.5 * (1.0 - np.cos(math.pi * t[up] / ramp_s))
    w[down] = 0.5 * (1.0 - np.cos(math.pi * (duration_s - t[down]) / ramp_s))
    return w


def _to_rest(t, a, w):
    """``a`` less the multiple of ``w`` that makes its integral (the end velocity) zero."""
    return a - (np.trapezoid(a, t) / np.trapezoid(w, t)) * w


def white_noise(rms_m_s2: float, band_low_hz: float, band_high_hz: float, duration_s: float, seed: int):
    """(t [s], a [m/s2]) of band-limited Gaussian white noise (see the module docstring)."""
    dt = sample_step_s(band_high_hz)
    n = int(math.ceil(duration_s / dt)) + 1
    t = np.arange(n) * dt
    t[-1] = duration_s
    rng = np.random.default_rng(int(seed))
    f = np.fft.rfftfreq(n, dt)
    spec = rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)
    spec[(f < band_low_hz) | (f > band_high_hz)] = 0.0
    a = np.fft.irfft(spec, n)
    w = _window(t, duration_s, taper_s(duration_s, band_low_hz))
    a = _to_rest(t, a * w, w)
    full = w >= 1.0
    a *= rms_m_s2 / math.sqrt(float(np.mean(a[full] ** 2)))
    return t, a


def log_sweep(peak_m_s2: float, start_hz: float, end_hz: float, duration_s: float):
    """(t [s], a [m/s2]) of a logarithmic sweep from ``start_hz`` to ``end_hz``."""
    dt = sample_step_s(max(start_hz, end_hz))
    n = int(math.ceil(duration_s / dt)) + 1
    t = np.arange(n) * dt
    t[-1] = duration_s
    big_l = duration_s / math.log(end_hz / start_hz)
    w = _window(t, duration_s, taper_s(duration_s, min(start_hz, end_hz)))
    a = np.sin(2.0 * math.pi * start_hz * big_l * np.expm1(t / big_l)) * w
    a = _to_rest(t, a, w)
    return t, a * (peak_m_s2 / float(np.max(np.abs(a))))


def broadband_record(kind: str, amplitude, band_low_hz, band_high_hz, duration_s, seed):
    """The record of a broadband kind: white noise (``amplitude`` = RMS) or sweep (= peak)."""
    if kind == "white_noise":
        return white_noise(amplitude, band_low_hz, band_high_hz, duration_s, seed)
    return log_sweep(amplitude, band_low_hz, band_high_hz, duration_s)


def check_broadband(kind, amplitude, band_low_hz, band_high_hz, duration_s, prefix="") -> None:
    """Refuse a broadband motion that cannot be made, naming the field, value and range."""
    from .errors import require, require_range
    from .motion import MAX_BASE_ACCELERATION_M_S2, MAX_FREQUENCY_HZ

    require_range(prefix + "band_low_hz", band_low_hz, 0.0, MAX_FREQUENCY_HZ, "Hz", lo_open=True)
    require_range(prefix + "band_high_hz", band_high_hz, band_low_hz, MAX_FREQUENCY_HZ, "Hz", lo_open=True)
    require_range(prefix + "signal_duration_s", duration_s, 0.0, MAX_SIGNAL_DURATION_S, "s", lo_open=True)
    require(
        prefix + "signal_duration_s",
        duration_s,
        f"at least 4 periods of band_low_hz ({4.0 / band_low_hz:g} s)",
        duration_s * band_low_hz >= 4.0,
    )
    # White noise peaks near 4-5 x its RMS: refuse before generating what the checks would refuse.
    peak = abs(amplitude) * (5.0 if kind == "white_noise" else 1.0)
    require(
        prefix + "amplitude",
        amplitude,
        f"a {'RMS' if kind == 'white_noise' else 'peak'} acceleration with peak <= "
        f"{MAX_BASE_ACCELERATION_M_S2:g} m/s2 (white noise: RMS <= {MAX_BASE_ACCELERATION_M_S2 / 5:g})",
        peak <= MAX_BASE_ACCELERATION_M_S2 and amplitude > 0,
    )
