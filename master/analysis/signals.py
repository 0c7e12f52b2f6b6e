"""Signal measures shared by the run summary, the plots, studies, accuracy and reproduce."""

import numpy as np

# A recorded signal's unit from its name's last word (node4.acceleration, base_force, ...).
UNITS = {
    "acceleration": "m/s2",
    "velocity": "m/s",
    "displacement": "m",
    "slip": "m",
    "force": "N",
    "ratio": "-",
}


def unit_of(signal: str) -> str:
    """The unit of a recorded signal, from the quantity its name ends with, before an axis
    suffix ``_x`` ('-' if none)."""
    signal = signal[:-2] if signal.endswith("_x") else signal
    for key, unit in UNITS.items():
        if signal.endswith(key):
            return unit
    return "-"


def top_node(names) -> str | None:
    """'nodeN' with the largest N among signal names like '[label/]nodeN.quantity': the top of
    the structure (the frame FMU's last output node), whatever its node count; None if none."""
    nodes = set()
    for name in names:
        tail = str(name).rsplit("/", 1)[-1]
        head = tail.split(".", 1)[0]
        if head.startswith("node") and head[4:].isdigit() and "." in tail:
            nodes.add(int(head[4:]))
    return f"node{max(nodes)}" if nodes else None


def peak(values) -> float | None:
    """Largest absolute value of a signal; None for an empty one."""
    v = np.asarray(values)
    return float(np.max(np.abs(v))) if v.size else None


def rms(values) -> float | None:
    """Root mean square of a signal; None for an empty one."""
    v = np.asarray(values)
    return float(np.sqrt(np.mean(np.square(v)))) if v.size else None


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
