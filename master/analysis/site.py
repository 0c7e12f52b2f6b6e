"""What a site-response user reads off a run: transfer function, response spectra, Arias.

All functions take uniformly sampled accelerograms (time [s], acceleration [m/s2]).

- :func:`transfer_function`: the surface/bedrock transfer function by the H1 estimator
  (cross spectrum over the input's auto spectrum, Welch-averaged), with the magnitude-squared
  coherence, and optional Konno-Ohmachi smoothing (:func:`konno_ohmachi`).
- :func:`response_spectrum`: the pseudo-spectral acceleration of damped SDOF oscillators by
  the exact recursion for a piecewise-linear input (Nigam & Jennings 1969), vectorised over
  the periods.
- :func:`arias`: Arias intensity pi/(2 g) int a^2 dt and the 5-95 % significant duration.
- :func:`depth_profile`: peak and RMS acceleration at the bedrock, each layer-interface probe
  and the surface band, and each layer's vertical strain between its neighbouring points.
"""

import math

import numpy as np

from master.analysis.signals import peak, rms
from sandframe_common.errors import ConfigError
from sandframe_common.records import G  # standard gravity [m/s2]

COHERENCE_MIN = 0.8  # coherence above which |H1| is read as a result (peak, first mode)
PEAK_KEY = f"where_coherence_above_{COHERENCE_MIN}"  # summary.json: peak_frequency_hz_<this>, ...


def sample_step(t_s) -> float:
    """The constant sampling step of a time grid [s]; refused if too short or not uniform."""
    t_s = np.asarray(t_s, dtype=float)
    if t_s.size < 3:
        raise ConfigError(f"a record of {t_s.size} samples is too short: expected at least 3")
    dt = np.diff(t_s)
    h = float(dt.mean())
    if not (h > 0 and np.allclose(dt, h, rtol=1e-6, atol=0.0)):
        raise ConfigError("the record is not uniformly sampled: expected a constant time step")
    return h


# --------------------------------------------------------------------------- transfer function


def konno_ohmachi(f_hz: np.ndarray, values: np.ndarray, b: float = 40.0) -> np.ndarray:
    """Konno-Ohmachi (1998) smoothing on a log-frequency window of bandwidth ``b``.

    W(f, fc) = [sin(b log10(f/fc)) / (b log10(f/fc))]^4, normalised per centre frequency; the
    zero-frequency bin is kept as it is."""
    if not b > 0:
        raise ConfigError(f"b = {b!r} is not allowed: expected b > 0")
    f = np.asarray(f_hz, dtype=float)
    v = np.asarray(values, dtype=float)
    out = v.copy()
    pos = f > 0
    fp, vp = f[pos], v[pos]
    with np.errstate(divide="ignore", invalid="ignore"):
        x = b * np.log10(fp[None, :] / fp[:, None])
        w = np.where(x == 0.0, 1.0, (np.sin(x) / x) ** 4)
    w[np.abs(x) > np.pi * 4] = 0.0  # beyond a few side lobes the window is negligible
    out[pos] = (w @ vp) / w.sum(axis=1)
    return out


def h1_estimate(x, y, fs_hz: float, nperseg: int):
    """(frequency [Hz], H1 = P_xy / P_xx, P_xx, P_xy) of output ``y`` over input ``x`` (Welch,
    Hann window, half overlap); P_xx is floored at 1e-30 of its peak (no division by zero)."""
    from scipy import signal

    f, pxy = signal.csd(x, y, fs=fs_hz, nperseg=nperseg)
    _, pxx = signal.welch(x, fs=fs_hz, nperseg=nperseg)
    return f, pxy / np.maximum(pxx, 1e-30 * max(float(pxx.max()), 1e-300)), pxx, pxy


def transfer_function(t_s, surface, bedrock, nperseg: int | None = None, smoothing_b: float | None = None):
    """{'frequency_hz', 'amplitude' (|H1|), 'phase_rad', 'coherence', 'nperseg'}.

    H1 = P_xy / P_xx with x the bedrock and y the surface acceleration (Welch, Hann window,
    half overlap). The default segment is a quarter of the record (a power of two, >= 16
    samples): several averages, so the coherence means something."""
    from scipy import signal

    h = sample_step(t_s)
    x, y = np.asarray(bedrock, dtype=float), np.asarray(surface, dtype=float)
    n = x.size
    if nperseg is None:
        nperseg = max(16, 2 ** int(math.floor(math.log2(max(n // 4, 16)))))
    if not 8 <= nperseg <= n:
        raise ConfigError(f"nperseg = {nperseg} is not allowed: expected 8 <= nperseg <= {n} (the record)")
    f, h1, pxx, pxy = h1_estimate(x, y, 1.0 / h, nperseg)
    floor = 1e-30 * max(float(pxx.max()), 1e-300)
    _, pyy = signal.welch(y, fs=1.0 / h, nperseg=nperseg)
    coh = np.abs(pxy) ** 2 / np.maximum(pxx * pyy, floor**2)
    amp = np.abs(h1)
    if smoothing_b is not None:
        amp = konno_ohmachi(f, amp, smoothing_b)
    return {"frequency_hz": f, "amplitude": amp, "phase_rad": np.angle(h1), "coherence": np.clip(coh, 0, 1),
            "nperseg": nperseg}  # fmt: skip


# --------------------------------------------------------------------------- response spectra


def nigam_jennings(period_s, damping: float, dt: float):
    """Coefficients (A, B) of the exact recursion for x'' + 2 z w x' + w^2 x = -a(t) with a(t)
    linear over each step: [x, v]_{i+1} = A [x, v]_i + B [a_i, a_{i+1}], one per period.

    Returns arrays A (P, 2, 2) and B (P, 2, 2)."""
    w = 2.0 * np.pi / np.asarray(period_s, dtype=float)
    z = float(damping)
    if not 0.0 <= z < 1.0:
        raise ConfigError(f"damping = {damping!r} is not allowed: expected 0 <= damping < 1")
    wd = w * math.sqrt(1.0 - z * z)
    e = np.exp(-z * w * dt)
    s, c = np.sin(wd * dt), np.cos(wd * dt)
    r = z / math.sqrt(1.0 - z * z)
    a = np.empty((w.size, 2, 2))
    a[:, 0, 0] = e * (r * s + c)
    a[:, 0, 1] = e * s / wd
    a[:, 1, 0] = -w / math.sqrt(1.0 - z * z) * e * s
    a[:, 1, 1] = e * (c - r * s)
    k1 = (2.0 * z * z - 1.0) / (w * w * dt)
    k2 = 2.0 * z / (w**3 * dt)
    b = np.empty((w.size, 2, 2))
    b[:, 0, 0] = e * ((k1 + z / w) * s / wd + (k2 + 1.0 / (w * w)) * c) - k2
    b[:, 0, 1] = -e * (k1 * s / wd + k2 * c) - 1.0 / (w * w) + k2
    q = wd * s + z * w * c
    b[:, 1, 0] = e * ((k1 + z / w) * (c - r * s) - (k2 + 1.0 / (w * w)) * q) + 1.0 / (w * w * dt)
    b[:, 1, 1] = -e * (k1 * (c - r * s) - k2 * q) - 1.0 / (w * w * dt)
    return a, b


def sdof_response(t_s, acc, period_s, damping: float = 0.05):
    """Relative displacement x (P, N) and velocity v (P, N) of oscillators at rest at t[0]."""
    h = sample_step(t_s)
    acc = np.asarray(acc, dtype=float)
    periods = np.atleast_1d(np.asarray(period_s, dtype=float))
    if not np.all(periods > 0):
        raise ConfigError("periods must be > 0 s")
    a, b = nigam_jennings(periods, damping, h)
    x = np.zeros((periods.size, acc.size))
    v = np.zeros((periods.size, acc.size))
    xi = np.zeros(periods.size)
    vi = np.zeros(periods.size)
    for i in range(acc.size - 1):  # a loop over time, vectorised over the periods
        a0, a1 = acc[i], acc[i + 1]
        xn = a[:, 0, 0] * xi + a[:, 0, 1] * vi + b[:, 0, 0] * a0 + b[:, 0, 1] * a1
        vi = a[:, 1, 0] * xi + a[:, 1, 1] * vi + b[:, 1, 0] * a0 + b[:, 1, 1] * a1
        xi = xn
        x[:, i + 1], v[:, i + 1] = xi, vi
    return x, v


def default_periods(t_s) -> np.ndarray:
    """60 log-spaced periods from 4 sampling steps (shorter ones the record cannot resolve) to 2 s
    or half the record, whichever is shorter (an oscillator slower than that has not swung twice
    within the record: its peak says more of the record's length than of its content)."""
    h = sample_step(t_s)
    t_min = max(4.0 * h, 0.005)
    t_max = min(2.0, 0.5 * float(np.asarray(t_s)[-1] - np.asarray(t_s)[0]))
    return np.geomspace(t_min, max(t_max, 2.0 * t_min), 60)


def response_spectrum(t_s, acc, periods_s=None, damping: float = 0.05) -> dict:
    """{'period_s', 'psa_m_s2' (w^2 max|x|), 'sd_m' (max|x|), 'damping'}."""
    periods = default_periods(t_s) if periods_s is None else np.asarray(periods_s, dtype=float)
    x, _ = sdof_response(t_s, acc, periods, damping)
    sd = np.max(np.abs(x), axis=1)
    w = 2.0 * np.pi / periods
    return {"period_s": periods, "psa_m_s2": w * w * sd, "sd_m": sd, "damping": damping}


# --------------------------------------------------------------------------- Arias intensity


def arias(t_s, acc, g: float = G) -> dict:
    """{'arias_m_s' (pi/(2g) int a^2 dt, trapezoidal), 'significant_duration_s' (5-95 %),
    't5_s', 't95_s'}."""
    t = np.asarray(t_s, dtype=float)
    a2 = np.asarray(acc, dtype=float) ** 2
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (a2[1:] + a2[:-1]) * np.diff(t))]) * math.pi / (2.0 * g)
    total = float(cum[-1])
    if total == 0.0:
        return {"arias_m_s": 0.0, "significant_duration_s": 0.0, "t5_s": None, "t95_s": None}
    t5 = float(np.interp(0.05 * total, cum, t))
    t95 = float(np.interp(0.95 * total, cum, t))
    return {"arias_m_s": total, "significant_duration_s": t95 - t5, "t5_s": t5, "t95_s": t95}


# --------------------------------------------------------------------------- one run's summary


MIN_SAMPLES = 32  # shorter records have no meaningful Welch average or spectrum


def site_response(t_s, surface, bedrock, damping: float = 0.05, smoothing_b: float | None = None) -> dict:
    """The numbers summary.json carries for a run with soil (spectra as lists)."""
    tf = transfer_function(t_s, surface, bedrock, smoothing_b=smoothing_b)
    sb = response_spectrum(t_s, bedrock, damping=damping)
    ss = response_spectrum(t_s, surface, periods_s=sb["period_s"], damping=damping)
    k = int(np.argmax(np.where(tf["coherence"] > COHERENCE_MIN, tf["amplitude"], 0.0)[1:])) + 1
    ratio = ss["psa_m_s2"] / np.maximum(sb["psa_m_s2"], 1e-300)
    return {
        "transfer_function": {
            "estimator": "H1 (Welch, Hann, half overlap)",
            "konno_ohmachi_b": smoothing_b,
            "nperseg": tf["nperseg"],
            "frequency_hz": tf["frequency_hz"].tolist(),
            "amplitude": tf["amplitude"].tolist(),
            "coherence": tf["coherence"].tolist(),
            f"peak_frequency_hz_{PEAK_KEY}": float(tf["frequency_hz"][k]),
            f"peak_amplitude_{PEAK_KEY}": float(tf["amplitude"][k]),
        },
        "response_spectrum": {
            "damping": damping,
            "method": "Nigam-Jennings exact piecewise-linear recursion",
            "period_s": sb["period_s"].tolist(),
            "psa_bedrock_m_s2": sb["psa_m_s2"].tolist(),
            "psa_surface_m_s2": ss["psa_m_s2"].tolist(),
            "psa_ratio_surface_over_bedrock": ratio.tolist(),
            "peak_psa_ratio": float(ratio.max()),
            "period_of_peak_psa_ratio_s": float(sb["period_s"][int(np.argmax(ratio))]),
        },
        "arias": {"bedrock": arias(t_s, bedrock), "surface": arias(t_s, surface)},
    }


# --------------------------------------------------------------------------- the steady window


def half_power_band(amp, k: int) -> tuple[int, int]:
    """(lo, hi): the nearest bins on either side of peak ``k`` where |H| falls to 1/sqrt(2)
    of the peak or below (or the grid's ends)."""
    half = amp[k] / math.sqrt(2.0)
    lo = k
    while lo > 0 and amp[lo] > half:
        lo -= 1
    hi = k
    while hi < amp.size - 1 and amp[hi] > half:
        hi += 1
    return lo, hi


def first_mode(tf: dict) -> tuple[float | None, float | None]:
    """(f1 [Hz], damping ratio) of the transfer function's first coherent peak: the largest
    |H1| where the coherence exceeds COHERENCE_MIN, its damping from the half-power bandwidth
    (None where the band is not resolved by the frequency grid)."""
    f, amp, coh = np.asarray(tf["frequency_hz"]), np.asarray(tf["amplitude"]), np.asarray(tf["coherence"])
    ok = (coh > COHERENCE_MIN) & (f > 0)
    if not ok.any():
        return None, None
    k = int(np.flatnonzero(ok)[np.argmax(amp[ok])])
    lo, hi = half_power_band(amp, k)
    if lo == 0 or hi == amp.size - 1 or hi - lo < 3:
        return float(f[k]), None
    return float(f[k]), float((f[hi] - f[lo]) / (2.0 * f[k]))


def steady_from(t_s, surface, bedrock, t_ramp_s: float = 0.0, assumed_damping: float = 0.05,
                first: tuple | None = None) -> dict:  # fmt: skip
    """Default start of the steady window: after the ramp and the deposit's first-mode settling
    time 3 / (2 pi f1 zeta1) (95 % of a first-mode transient decayed), at most half the run.

    ``first``: (f1 [Hz], zeta1) of the run's resonances in order (the run summary's
    ``site_response.resonances``: the lowest coherent resonance, not the tallest peak, which can
    be a higher mode); without it, the run's own transfer function's first coherent peak
    (:func:`first_mode`). An unresolved damping is taken as ``assumed_damping`` and said so."""
    t = np.asarray(t_s, dtype=float)
    if first is not None:
        f1, z1 = first
    else:
        f1, z1 = first_mode(transfer_function(t, surface, bedrock))
    out = {"f1_hz": f1, "zeta1": z1, "zeta1_assumed": z1 is None, "ramp_s": t_ramp_s}
    zeta = assumed_damping if z1 is None else max(z1, 1e-3)
    settle = 3.0 / (2.0 * math.pi * f1 * zeta) if f1 else math.inf
    half = t[0] + 0.5 * (t[-1] - t[0])
    out["settling_s"] = settle if f1 else None
    out["steady_from_s"] = float(min(t_ramp_s + settle, half))
    out["capped_at_half_the_run"] = bool(t_ramp_s + settle > half)
    notes = []
    if f1 is None:  # no settling time to wait: not the whole run with its start, the second half
        notes.append(
            f"no first mode found (no resonance with coherence above {COHERENCE_MIN} where the base has "
            "input): the window is the run's second half, not a measured steady state"
        )
    if t_ramp_s > out["steady_from_s"]:
        notes.append(
            f"the bedrock ramp lasts {t_ramp_s:.4g} s, past the window's start: the window lies inside "
            "the ramp; the run ends before a steady state (run longer than twice the ramp)"
        )
    out["within_ramp"] = bool(t_ramp_s > out["steady_from_s"])
    if notes:
        out["note"] = "; ".join(notes)
    return out


def window_metrics(t_s, signals: dict, t_from: float) -> dict:
    """Peak and RMS of every signal over [t_from, end] (the steady window)."""
    t = np.asarray(t_s, dtype=float)
    keep = t >= t_from
    out = {"from_s": float(t_from), "to_s": float(t[-1]), "peak": {}, "rms": {}}
    for name, v in signals.items():
        w = np.asarray(v)[keep]
        out["peak"][name] = peak(w)
        out["rms"][name] = rms(w)
    pb = out["peak"].get("bedrock_acceleration")
    if "surface_acceleration" in signals and pb:
        out["amplification_peak_surface_over_bedrock"] = out["peak"]["surface_acceleration"] / pb
    return out


# --------------------------------------------------------------------------- depth profile


def depth_profile(
    t_s, signals: dict, geometry: dict, t_from: float = -math.inf, axis: str = "y"
) -> dict | None:
    """Peak and RMS acceleration with depth, and the peak vertical strain of each layer, over
    [t_from, end]; ``axis`` 'x': the horizontal accelerations and each layer's shear strain
    (the ``*_x`` signals, the bedrock's as ``base_*_x``).

    The points, bottom up: the bedrock (height 0; signals ``bedrock_*``), the band at each
    layer interface (``probe{k}_*``, settled mean height ``geometry['probe_heights_m'][k-1]``)
    and the surface band (``surface_*``, ``geometry['surface_band_height_m']``). Depth is
    measured from the settled free surface (``geometry['settled_height_m']``). A layer's
    strain is (u_top - u_bottom) / (z_top - z_bottom) of its two neighbouring points'
    displacements from the settled state: positive in extension, the gravity state being 0.
    With probes at every interface, the layers between points are the deposit's layers.

    None when the run measured no probe (``record_probes`` off) or recorded no acceleration."""
    heights = list(geometry.get("probe_heights_m") or [])
    if not heights:
        return None
    t = np.asarray(t_s, dtype=float)
    keep = t >= t_from
    names = ["bedrock"] + [f"probe{k}" for k in range(1, len(heights) + 1)] + ["surface"]
    suffix = "_x" if axis == "x" else ""

    def signal(name: str, quantity: str) -> str:
        stem = "base" if (name == "bedrock" and axis == "x") else name
        return f"{stem}_{quantity}{suffix}"

    z = [0.0] + [float(h) for h in heights] + [float(geometry["surface_band_height_m"])]
    top = float(geometry.get("settled_height_m") or z[-1])

    def window(name):
        v = signals.get(name)
        return None if v is None else np.asarray(v, dtype=float)[keep]

    def peak_rms(w):
        return (peak(w), rms(w)) if w is not None and w.size else (None, None)

    points = []
    p_bed = peak_rms(window(signal("bedrock", "acceleration")))[0]
    for name, zk in zip(names, z, strict=True):
        p_acc, r_acc = peak_rms(window(signal(name, "acceleration")))
        points.append({
            "point": name, "height_m": zk, "depth_m": top - zk,
            "peak_acceleration_m_s2": p_acc, "rms_acceleration_m_s2": r_acc,
            "peak_over_bedrock": p_acc / p_bed if p_acc is not None and p_bed else None,
        })  # fmt: skip
    if all(p["peak_acceleration_m_s2"] is None for p in points):
        return None
    layers = []
    for k in range(len(z) - 1):
        lo, hi = window(signal(names[k], "displacement")), window(signal(names[k + 1], "displacement"))
        row = {"layer": k + 1, "bottom_m": z[k], "top_m": z[k + 1], "between": f"{names[k]}-{names[k + 1]}"}
        if lo is not None and hi is not None and lo.size:
            strain = (hi - lo) / (z[k + 1] - z[k])
            row.update(
                peak_strain=peak(strain),
                rms_strain=rms(strain),
                peak_compression=float(max(0.0, -strain.min())),
                peak_extension=float(max(0.0, strain.max())),
            )
        layers.append(row)
    return {
        "from_s": float(t[keep][0]) if keep.any() else None,
        "strain_convention": (
            "shear, (u_top - u_bottom) / thickness of the horizontal displacements (du/dz), 0 = settled"
            if axis == "x"
            else "vertical, (u_top - u_bottom) / thickness, positive in extension, 0 = settled"
        ),
        "points": points,
        "layers": layers,
    }
