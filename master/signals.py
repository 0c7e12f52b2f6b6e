"""Signal measures shared by the plots, the accuracy study and the paper reproduction."""

import numpy as np


def fourier_ratio(t_s: np.ndarray, numerator: np.ndarray, denominator: np.ndarray):
    """(frequency [Hz], |FFT(numerator)| / |FFT(denominator)|) of two signals on the same uniform
    grid; the denominator is floored at 1e-12 of its largest amplitude (no division by zero)."""
    h = float(np.mean(np.diff(t_s)))
    f = np.fft.rfftfreq(t_s.size, h)
    num, den = np.abs(np.fft.rfft(numerator)), np.abs(np.fft.rfft(denominator))
    return f, num / np.maximum(den, 1e-12 * max(float(den.max()), 1e-300))


def fourier_ratio_at(t_s: np.ndarray, numerator: np.ndarray, denominator: np.ndarray, f_hz: float) -> float:
    """The Fourier ratio at the frequency bin nearest ``f_hz``."""
    f, ratio = fourier_ratio(t_s, numerator, denominator)
    return float(ratio[int(np.argmin(np.abs(f - f_hz)))])
