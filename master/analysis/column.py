"""A soil column identified as a shaking table identifies it, and its continuum counterpart.

**The continuum.** A 1D viscoelastic column on a rigid base with a free top, vertical (P)
waves: each layer has a thickness h, a P-wave velocity v, a damping ratio zeta and a density
rho; its complex constrained modulus is M* = rho v^2 (1 + 2 i zeta) (Kramer's hysteretic
damping) and k* = omega sqrt(rho / M*). From the free top (u = 1, stress 0) a layer's
transfer matrix carries (u, sigma) down by h:

    u(h) = u cos(k* h) + sigma sin(k* h) / (M* k*),   sigma(h) = -u M* k* sin(k* h) + sigma cos(k* h)

and the surface/base transfer function is 1 / u(base). One layer: 1 / cos(k* H), resonances
at f_n = (2 n - 1) v / (4 H), so f1 = v / (4 H), f2 / f1 = 3, and the peak of |H| at f1 is
about 2 / (pi zeta) (Kramer 1996, eq. 7.24).

**The identification** (:func:`identify_column`), from a white-noise test's H1 and coherence:
the resonances in order (local maxima of |H1| standing out of the curve where the coherence
is above the threshold, refined by a parabola through the log amplitude), each with its
amplitude, coherence and a half-power damping estimate where the frequency grid resolves the
half-power band (at least 3 bins across it; else None, and said); v_p = 4 H f1; then the
uniform continuum (v, zeta) fitted to log |H1| over the coherent band by least squares,
weighted by the coherence, which gives the damping even when the half-power band is not
resolved; the agreement of the fitted continuum with the DEM as the RMS of log10 of their
ratio over the coherent band; and f2 / f1 against the continuum's 3.
"""

import math

import numpy as np

from .site import COHERENCE_MIN, half_power_band, transfer_function

PEAK_PROMINENCE = 2.0  # a resonance at least doubles |H1| over the valleys beside it
RELATIVE_PEAK_MIN = 0.1  # of the tallest resonance's |H1|
EXCITED_POWER = 0.01  # a bin where the base's power is below 1 % of its peak holds no input
DAMPING_FROM_FIT = "damping comes from the continuum fit only (a longer record resolves it)"
HALF_POWER_MIN_BINS = 6.0  # narrower half-power bands are the Welch window's, not the column's


def continuum_transfer(f_hz, layers) -> np.ndarray:
    """Surface/base acceleration transfer function of a layered viscoelastic column (complex).

    ``layers``: (thickness [m], v_p [m/s], damping ratio [-], density [kg/m3]) from the top
    down; the base is rigid, the top free."""
    w = 2.0 * math.pi * np.asarray(f_hz, dtype=float)
    u = np.ones_like(w, dtype=complex)
    s = np.zeros_like(w, dtype=complex)
    for h, v, zeta, rho in layers:
        m = rho * v * v * (1.0 + 2.0j * zeta)
        k = w * np.sqrt(rho / m)
        c, sn = np.cos(k * h), np.sin(k * h)
        mk = m * k
        with np.errstate(invalid="ignore", divide="ignore"):
            shift = np.where(np.abs(mk) > 0, sn / np.where(mk == 0, 1.0, mk), h / m)
        u, s = u * c + s * shift, -u * mk * sn + s * c
    return 1.0 / u


def _refine(f, amp, k) -> float:
    """Peak frequency by a parabola through log |H| at bins k-1, k, k+1."""
    if 0 < k < f.size - 1 and min(amp[k - 1], amp[k], amp[k + 1]) > 0:
        a, b, c = np.log(amp[k - 1]), np.log(amp[k]), np.log(amp[k + 1])
        den = a - 2 * b + c
        if den < 0:
            return float(f[k] + 0.5 * (a - c) / den * (f[1] - f[0]))
    return float(f[k])


def _half_power_damping(f, amp, k) -> float | None:
    """zeta = (f_b - f_a) / (2 f_n) from the half-power points, interpolated; None when the
    half-power band is narrower than HALF_POWER_MIN_BINS bins or leaves the grid: Welch's Hann
    window alone widens a sharp peak to about 3.4 bins at half power (measured: a column with
    zeta = 0.001, true band 0.2 bins, read as 3.4), and the widths add about in quadrature, so
    below 6 bins the width is more the window's than the column's."""
    half = amp[k] / math.sqrt(2.0)
    lo, hi = half_power_band(amp, k)
    if amp[lo] > half or amp[hi] > half:
        return None
    fa = np.interp(half, [amp[lo], amp[lo + 1]], [f[lo], f[lo + 1]])
    fb = np.interp(half, [amp[hi], amp[hi - 1]], [f[hi], f[hi - 1]])
    if fb - fa < HALF_POWER_MIN_BINS * (f[1] - f[0]):
        return None
    return float((fb - fa) / (2.0 * f[k]))


def resonances(f_hz, amplitude, coherence, n_max: int = 3, coherence_min: float = COHERENCE_MIN,
               f_max: float | None = None, excited=None) -> list:  # fmt: skip
    """The transfer function's resonances in order of frequency (see the module docstring).

    A peak counts where |H1| stands at least a factor PEAK_PROMINENCE above the higher of the
    minima on either side (a resonance, not Welch scatter: on a granular column driven at
    0.5 m/s2 a shoulder of f1 rose 1.5x above its valley) and lies in the coherent band: the coherence
    passes ``coherence_min`` within 4 bins of it. Its own coherence (the best of the peak bin
    and its neighbours) may not: Welch's leakage at a coarse resolution lowers the coherence at
    a sharp peak first. Such a peak is kept in its place, marked ``coherent: False``, so that
    the order f1, f2, f3 stays true (skipping it would call f2 the first resonance).
    ``excited`` (a mask over the bins): only where the base holds energy - below a white
    noise's band |H1| is noise even next to coherent bins (seen: a 'resonance' at 2 Hz under
    a 5-200 Hz input)."""
    from scipy import signal

    f, amp, coh = (np.asarray(x, dtype=float) for x in (f_hz, amplitude, coherence))
    log_amp = np.log(np.maximum(amp, 1e-300))
    peaks, _ = signal.find_peaks(log_amp, prominence=math.log(PEAK_PROMINENCE))
    out = []
    df = float(f[1] - f[0])
    for k in peaks:
        if f[k] <= 0 or (f_max is not None and f[k] > f_max) or (excited is not None and not excited[k]):
            continue
        if float(coh[max(k - 4, 0) : k + 5].max()) <= coherence_min:
            continue  # outside the coherent band: noise, not the column
        near = float(coh[max(k - 1, 0) : k + 2].max())
        zeta = _half_power_damping(f, amp, k)
        out.append(
            {
                "frequency_hz": _refine(f, amp, int(k)),
                "amplitude": float(amp[k]),
                "coherence": near,
                "coherent": near > coherence_min,
                "damping_ratio_half_power": zeta,
                "half_power_resolved": zeta is not None,
            }
        )
        if len(out) == 2 * n_max:  # some may fall to the relative-height rule below
            break
    # A column's resonances fall off as 1, 1/3, 1/5 of f1's |H| (a uniform viscoelastic column):
    # a "peak" under a tenth of the tallest is a wiggle of the estimate (seen: |H1| 1.7 at 11 Hz
    # under a granular column's f1 at 82 Hz with |H1| 18, its surface near g)
    tallest = max((r["amplitude"] for r in out), default=0.0)
    out = [r for r in out if r["amplitude"] >= RELATIVE_PEAK_MIN * tallest][:n_max]
    for r in out:
        r["resolution_hz"] = df
    return out


def fit_uniform(f_hz, amplitude, coherence, height_m: float, density: float, v0: float, zeta0: float,
                coherence_min: float = COHERENCE_MIN, f_max: float | None = None) -> dict:  # fmt: skip
    """(v_p, zeta) of the uniform continuum column whose |H| best matches ``amplitude`` in the
    log, over the bins where the coherence passes ``coherence_min`` (up to ``f_max``),
    weighted by the coherence. Starts from (v0, zeta0)."""
    from scipy.optimize import least_squares

    f, amp, coh = (np.asarray(x, dtype=float) for x in (f_hz, amplitude, coherence))
    use = (coh > coherence_min) & (f > 0) & (amp > 0)
    if f_max is not None:
        use &= f <= f_max
    if use.sum() < 4:
        return {"v_p_m_s": None, "damping_ratio": None, "bins": int(use.sum())}
    fw, aw, ww = f[use], np.log(amp[use]), np.sqrt(coh[use])

    def residual(p):
        v, zeta = p
        model = np.abs(continuum_transfer(fw, [(height_m, v, zeta, density)]))
        return ww * (np.log(model) - aw)

    best = None
    for z in (zeta0, 0.02, 0.1):  # the damping's basin is wide but not convex in log |H|
        sol = least_squares(residual, [v0, z], bounds=([0.3 * v0, 1e-4], [3.0 * v0, 0.5]), x_scale=[v0, 0.05])
        if best is None or sol.cost < best.cost:
            best = sol
    v, zeta = best.x
    model = np.abs(continuum_transfer(fw, [(height_m, v, zeta, density)]))
    return {
        "v_p_m_s": float(v),
        "damping_ratio": float(zeta),
        "bins": int(use.sum()),
        "rms_log10_ratio": float(np.sqrt(np.mean((np.log10(model) - np.log10(amp[use])) ** 2))),
    }


def identify_column(f_hz, amplitude, coherence, height_m: float, density: float,
                    coherence_min: float = COHERENCE_MIN, f_max: float | None = None,
                    excited=None) -> dict:  # fmt: skip
    """The column's small-strain properties from its H1 and coherence (module docstring);
    ``excited``: the bins where the base holds energy (see :func:`resonances`)."""
    found = resonances(f_hz, amplitude, coherence, coherence_min=coherence_min, f_max=f_max, excited=excited)
    out = {"resonances": found, "height_m": height_m, "density_kg_m3": density}
    if not found:
        out["note"] = (
            f"no resonance where the coherence passes {coherence_min}: a longer record, a stronger or "
            "wider-band input, or a coarser resolution"
        )
        return out
    f1 = found[0]["frequency_hz"]
    v_4h = 4.0 * height_m * f1
    zeta0 = found[0]["damping_ratio_half_power"] or 0.05
    fit = fit_uniform(f_hz, amplitude, coherence, height_m, density, v_4h, zeta0, coherence_min, f_max)
    out.update(
        f1_hz=f1,
        v_p_from_4Hf1_m_s=v_4h,
        constrained_modulus_from_4Hf1_pa=density * v_4h**2,
        continuum_fit=fit,
        f2_over_f1=(found[1]["frequency_hz"] / f1) if len(found) > 1 else None,
        f2_over_f1_continuum=3.0,
    )
    notes = []
    if not found[0]["coherent"]:
        notes.append(
            f"f1's peak has coherence {found[0]['coherence']:.2f} <= {coherence_min} at this resolution "
            f"({found[0]['resolution_hz']:.3g} Hz; Welch leakage at a sharp peak): f1 and its amplitude are "
            "uncertain; a longer record (a finer resolution) resolves it"
        )
    if not found[0]["half_power_resolved"]:
        notes.append(
            f"the half-power band of f1 spans fewer than {HALF_POWER_MIN_BINS:g} bins of "
            f"{found[0]['resolution_hz']:.3g} Hz: its " + DAMPING_FROM_FIT
        )
    if notes:
        out["note"] = "; ".join(notes)
    return out


def arrival_speed(heights_m, times_s) -> dict:
    """P-wave velocity from a pulse's arrival times at several heights: the slope of height
    against time by least squares, with the speed of each interval between neighbours."""
    h, t = np.asarray(heights_m, dtype=float), np.asarray(times_s, dtype=float)
    slope, intercept = np.polyfit(t, h, 1)
    intervals = [float((h[k + 1] - h[k]) / (t[k + 1] - t[k])) if t[k + 1] > t[k] else None
                 for k in range(h.size - 1)]  # fmt: skip
    return {"v_p_m_s": float(slope), "intercept_m": float(intercept), "interval_v_p_m_s": intervals}


def static_shear(heights_m, displacements_m, acceleration_m_s2: float, height_m: float) -> dict:
    """Shear-wave velocity from a static shear test: a column on a rigid base under a uniform
    horizontal body force per mass ``acceleration_m_s2`` (gravity tilted by a small angle) with
    a uniform shear modulus G shears as u(z) = (a / v_s^2) (H z - z^2 / 2) (tau(z) = rho a (H - z),
    du/dz = tau / G, u(0) = 0), so v_s^2 = a (H z - z^2 / 2) / u(z) at each measuring point (the
    v_s of the column below it); the whole profile's v_s by least squares on u = c s(z),
    c = a / v_s^2; ``shape_misfit``, the RMS of u - c s over the RMS of u, says how far the
    profile is from the uniform column's (0 for a uniform G; a G that grows with depth, as
    confinement makes it in a sand, bends it)."""
    z = np.asarray(heights_m, dtype=float)
    u = np.asarray(displacements_m, dtype=float)
    a, h = float(acceleration_m_s2), float(height_m)
    shape = h * z - 0.5 * z**2
    points = [
        {"height_m": float(zk), "displacement_m": float(uk),
         "v_s_m_s": float(math.sqrt(a * sk / uk)) if uk * a > 0 and sk > 0 else None}
        for zk, uk, sk in zip(z, u, shape, strict=True)
    ]  # fmt: skip
    c = float(np.dot(u, shape) / np.dot(shape, shape))
    fit_ok = c * a > 0
    # each interval's own v_s from its strain, bottom up (the base at z = 0, u = 0):
    # du/dz = a (H - z_mid) / v_s^2 over it
    zz, uu = np.concatenate([[0.0], z]), np.concatenate([[0.0], u])
    intervals = []
    for k in range(z.size):
        dz, du, mid = zz[k + 1] - zz[k], uu[k + 1] - uu[k], 0.5 * (zz[k] + zz[k + 1])
        ok = dz > 0 and du * a > 0 and h > mid
        intervals.append({"bottom_m": float(zz[k]), "top_m": float(zz[k + 1]),
                          "v_s_m_s": float(math.sqrt(a * (h - mid) * dz / du)) if ok else None})  # fmt: skip
    misfit = float(np.sqrt(np.mean((u - c * shape) ** 2)) / np.sqrt(np.mean(u**2))) if np.any(u) else None
    return {
        "v_s_m_s": float(math.sqrt(a / c)) if fit_ok else None,
        "acceleration_m_s2": a,
        "height_m": h,
        "points": points,
        "intervals": intervals,
        "shape_misfit": misfit,
    }


def travel_time(t_s, reference, signal_values, t_max_s: float) -> float:
    """Delay [s] of ``signal_values`` behind ``reference`` (a pulse passing two points): the lag
    of their cross-correlation's peak over [t_0, t_max_s], refined by a parabola.

    The cross-correlation times the pulse's centre of energy, whatever its shape does on the
    way; a threshold on the first arrival does not: measured on a granular column, the time a
    pulse first reaches half its peak gave speeds 12-30 % above the cross-correlation's, and
    they changed with the threshold and the pulse length (the pulse steepens and the free top
    doubles it), while the cross-correlation gave the same speed for pulses 0.25 to 2 ms long
    (docs/deposit)."""
    t = np.asarray(t_s, dtype=float)
    use = t <= t_max_s
    a, b = np.asarray(reference, dtype=float)[use], np.asarray(signal_values, dtype=float)[use]
    c = np.correlate(b, a, "full")
    k = int(np.argmax(c))
    shift = 0.0
    if 0 < k < c.size - 1:
        den = c[k - 1] - 2 * c[k] + c[k + 1]
        if den < 0:
            shift = 0.5 * (c[k - 1] - c[k + 1]) / den
    return float((k - (a.size - 1) + shift) * (t[1] - t[0]))


def resonance_summary(t_s, surface, bedrock, n_max: int = 3, coherence_min: float = COHERENCE_MIN) -> dict:
    """A run's resonances in order (f1, f2, f3: frequency, |H1|, coherence, half-power damping),
    at the finest resolution that resolves f1: H1 with segments of a quarter of the record (7
    averages with half overlap), and if f1's peak is not coherent or its half-power band not
    resolved there, of half the record (3 averages). Says which, and what stays unresolved."""
    from scipy import signal

    from .site import sample_step

    n = len(t_s)
    quarter = max(16, 2 ** int(math.floor(math.log2(max(n // 4, 16)))))
    out = None
    for nperseg in dict.fromkeys((quarter, min(2 * quarter, n))):
        tf = transfer_function(t_s, surface, bedrock, nperseg=nperseg)
        _, pxx = signal.welch(np.asarray(bedrock, dtype=float), fs=1.0 / sample_step(t_s), nperseg=nperseg)
        excited = pxx >= EXCITED_POWER * float(pxx.max())
        found = resonances(tf["frequency_hz"], tf["amplitude"], tf["coherence"], n_max, coherence_min,
                           excited=excited)  # fmt: skip
        out = {
            "resonances": found,
            "nperseg": int(nperseg),
            "resolution_hz": 1.0 / (nperseg * sample_step(t_s)),
        }
        if found and found[0]["coherent"] and found[0]["half_power_resolved"]:
            return out
    if not out["resonances"]:
        out["note"] = f"no resonance in the band where the coherence passes {coherence_min}"
    elif not out["resonances"][0]["coherent"]:
        out["note"] = (f"f1's peak is not coherent even at {out['resolution_hz']:.3g} Hz: a longer record "
                       "(or a broadband input) resolves it")  # fmt: skip
    else:
        out["note"] = (f"f1's half-power band is not resolved at {out['resolution_hz']:.3g} Hz: its damping "
                       "needs a longer record")  # fmt: skip
    return out


FREE_DECAY_BAND = (0.7, 1.4)  # of f1: the pass band that isolates the first mode's ring-down
FREE_DECAY_MIN_CYCLES = 4.0  # a decay rate read over fewer cycles than this is not given
FREE_DECAY_FLOOR = 0.05  # the fit stops where the envelope has fallen to 5 % of its start
# The decay rate's 95 % CI half-width (the line's standard error widened for correlated
# residuals) may be at most this fraction of the rate: else the tail does not say how fast it
# decays (two modes beating, the deposit's own motion, or too slow a decay for the window).
# Not r2: a slow decay (zeta 0.003 at 12 Hz falls 20 % in a second) has r2 0.7-0.9 even
# noiseless, the wiggles of a neighbour mode against a small trend, yet its rate is known to 10 %.
FREE_DECAY_MAX_REL_CI = 0.5


def free_decay_damping(t_s, acceleration, f1_hz: float, rest_from_s: float) -> dict:
    """The first mode's damping ratio from the free ring-down after the base came to rest.

    A white-noise record that ends at rest (the broadband kinds taper to zero and stop at their
    ``signal_duration_s``) leaves the column ringing at its modes. Band-passed around f1
    (FREE_DECAY_BAND; a zero-phase Butterworth of order 4 over the whole record), the tail is
    one mode's decaying cosine a e^{-sigma t} cos(omega_d t); sigma is the slope of the log of
    its Hilbert envelope, fitted by least squares from three filter time constants after
    ``rest_from_s`` (the filter's smear of the forced part) until the envelope falls to
    FREE_DECAY_FLOOR of its start or the record ends; omega_d from the tail's zero crossings;
    zeta = sigma / sqrt(sigma^2 + omega_d^2), given when sigma's 95 % CI is within
    FREE_DECAY_MAX_REL_CI of it.

    Why: the half-power band of a lightly damped column (zeta ~ 0.01 at 16 Hz: 0.3 Hz wide) needs
    a record of 30-60 s to be resolved by Welch bins; its ring-down needs a second or two.
    Returns {'damping_ratio', 'damping_ratio_ci95', 'frequency_hz', 'cycles', 'r2',
    'window_s'} or, when it cannot be read, {'damping_ratio': None, 'note'} with the reason."""
    from scipy import signal

    from .site import sample_step

    t, a = np.asarray(t_s, dtype=float), np.asarray(acceleration, dtype=float)
    h = sample_step(t)
    out: dict = {"damping_ratio": None, "rest_from_s": float(rest_from_s)}
    nyquist = 0.5 / h
    lo, hi = FREE_DECAY_BAND[0] * f1_hz, FREE_DECAY_BAND[1] * f1_hz
    if not (f1_hz > 0 and hi < nyquist):
        out["note"] = f"f1 = {f1_hz!r} Hz: expected 0 < {FREE_DECAY_BAND[1]} f1 < the Nyquist {nyquist:g} Hz"
        return out
    settle_s = 3.0 / (math.pi * (hi - lo))  # three time constants of the band-pass
    start = rest_from_s + settle_s
    tail = t >= start
    if tail.sum() < 8 or (t[-1] - start) * f1_hz < FREE_DECAY_MIN_CYCLES:
        out["note"] = (
            f"the record runs {max(t[-1] - rest_from_s, 0.0):.3g} s past the base's rest at "
            f"{rest_from_s:.4g} s: a ring-down read over {FREE_DECAY_MIN_CYCLES:g} cycles of f1 after "
            f"the filter settles needs {settle_s + FREE_DECAY_MIN_CYCLES / f1_hz:.3g} s"
        )
        return out
    sos = signal.butter(2, [lo, hi], btype="bandpass", fs=1.0 / h, output="sos")
    x = signal.sosfiltfilt(sos, a - float(np.mean(a)))
    env = np.abs(signal.hilbert(x))
    # the Hilbert envelope is off at the record's end (the transform is circular): stop a cycle short
    use = tail & (t <= t[-1] - 1.0 / f1_hz)
    e = env[use]
    if e.size < 8 or not e[0] > 0:
        out["note"] = "no ring-down: the band-passed tail is zero"
        return out
    below = np.nonzero(e < FREE_DECAY_FLOOR * e[0])[0]
    stop = int(below[0]) if below.size else e.size
    tw, ew, xw = t[use][:stop], e[:stop], x[use][:stop]
    cycles = (tw[-1] - tw[0]) * f1_hz if tw.size > 1 else 0.0
    if cycles < FREE_DECAY_MIN_CYCLES:
        out["note"] = (f"the ring-down falls to {FREE_DECAY_FLOOR:g} of its start within {cycles:.2g} cycles "
                       "of f1: too fast to read (or no mode at f1)")  # fmt: skip
        return out
    y = np.log(ew)
    (slope, icept), cov = np.polyfit(tw, y, 1, cov=True)
    resid = y - (slope * tw + icept)
    r2 = 1.0 - float(np.sum(resid**2)) / max(float(np.sum((y - y.mean()) ** 2)), 1e-300)
    crossings = np.nonzero(np.signbit(xw[1:]) != np.signbit(xw[:-1]))[0]
    f_d = (0.5 * (crossings.size - 1) / (tw[crossings[-1]] - tw[crossings[0]])
           if crossings.size >= 3 else float(f1_hz))  # fmt: skip
    sigma, w_d = -float(slope), 2.0 * math.pi * float(f_d)
    # The residuals are correlated over about a period, so the line's own standard error is
    # too small by about sqrt(samples per period): widened by that factor.
    per_period = 1.0 / (f_d * h)
    se = math.sqrt(float(cov[0, 0]) * per_period)
    out.update(
        frequency_hz=float(f_d),
        decay_rate_1_s=sigma,
        cycles=float(cycles),
        r2=float(r2),
        window_s=[float(tw[0]), float(tw[-1])],
        envelope_start_m_s2=float(ew[0]),
    )
    if not sigma > 0:
        out["note"] = f"the band-passed tail does not decay (rate {sigma:.3g} 1/s): no ring-down at f1"
        return out
    if 1.96 * se > FREE_DECAY_MAX_REL_CI * sigma:
        out["note"] = (
            f"the decay rate {sigma:.3g} +- {1.96 * se:.2g} 1/s is not known to {FREE_DECAY_MAX_REL_CI:.0%}: "
            "more than one mode in the band, the deposit's own motion, or a decay too slow for the "
            "record (a longer ring-down); no damping read"
        )
        return out

    def zeta_of(s):
        return s / math.hypot(s, w_d)

    out["damping_ratio"] = float(zeta_of(sigma))
    out["damping_ratio_ci95"] = [
        float(zeta_of(max(sigma - 1.96 * se, 0.0))),
        float(zeta_of(sigma + 1.96 * se)),
    ]
    return out


def ring_down_summary(t_s, surface, bedrock, rest_from_s: float) -> dict:
    """:func:`resonance_summary` of a broadband signal that stops at ``rest_from_s`` (H1 over
    the signal only) with f1's damping from the ring-down after it (``free_decay``:
    :func:`free_decay_damping`); where that damping is read, the note says so."""
    t = np.asarray(t_s, dtype=float)
    s = np.asarray(surface, dtype=float)
    forced = t <= rest_from_s
    out = resonance_summary(t[forced], s[forced], np.asarray(bedrock, dtype=float)[forced])
    first = (out["resonances"] or [None])[0]
    out["free_decay"] = (
        free_decay_damping(t, s, first["frequency_hz"], rest_from_s)
        if first is not None
        else {"damping_ratio": None, "rest_from_s": float(rest_from_s), "note": "no f1 to ring down at"}
    )
    if out["free_decay"]["damping_ratio"] is not None and out.get("note", "").startswith("f1's half-power"):
        out["note"] = (f"f1's half-power band is not resolved at {out['resolution_hz']:.3g} Hz: its damping "
                       "is read from the ring-down after the signal (free_decay)")  # fmt: skip
    return out
