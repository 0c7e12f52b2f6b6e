"""The DEM column against pystrata's linear SH column (the ``crosscheck`` extra).

pystrata (Kottke's site-response code, SHAKE's linear-equivalent lineage) propagates vertically
travelling SH waves through a layered viscoelastic column. Given what a horizontal deposit test
measured of the DEM column - its density, its shear-wave velocity profile (each interval's, from
the static tilt: long waves, as the column's modes see them) and f1's damping from the ring-down
(with its 95 % interval) - pystrata's column on a rigid base, input "within" at the base, predicts
the DEM column's transfer function. The prediction is drawn through the estimator the DEM's own
went through: the base record the DEM saw, filtered by pystrata's transfer function, then Welch's
H1 with the same segments, so the comparison holds the estimator's bias (a peak narrower than
its bins reads low) on both sides.
"""

import numpy as np

from .column import resonances


def pystrata_transfer(f_hz, layers, modulus: str = "seed") -> np.ndarray:
    """pystrata's complex surface / base acceleration transfer function of ``layers`` (thickness
    [m], v_s [m/s], damping ratio [-], density [kg/m3]; top first) on a rigid base, input
    within at the base. ``modulus`` is pystrata's complex-modulus model: 'seed', G (1 + 2 i
    zeta), is ours (master.analysis.column); 'kramer' differs by zeta^2."""
    import pystrata

    old = pystrata.site.COMP_MODULUS_MODEL
    pystrata.site.COMP_MODULUS_MODEL = modulus
    try:
        g = 9.81 / 1000.0  # pystrata takes unit weights in kN/m3
        profile = pystrata.site.Profile(
            [pystrata.site.Layer(pystrata.site.SoilType(f"l{i}", rho * g, None, zeta), h, v)
             for i, (h, v, zeta, rho) in enumerate(layers)]
            + [pystrata.site.Layer(pystrata.site.SoilType("rigid", 1e3, None, 0.0), 0.0, 1e9)]
        )  # fmt: skip
        depth = sum(layer[0] for layer in layers)
        calc = pystrata.propagation.LinearElasticCalculator()
        base = profile.location("within", depth=depth)
        calc(pystrata.motion.Motion(freqs=np.asarray(f_hz, dtype=float)), profile, base)
        return np.asarray(calc.calc_accel_tf(base, profile.location("outcrop", depth=0.0)))
    finally:
        pystrata.site.COMP_MODULUS_MODEL = old


def filtered(t_s, base, transfer) -> np.ndarray:
    """The surface record a column of transfer function ``transfer(f_hz)`` gives under ``base``
    (zero-padded four times, so the column's ring-down does not wrap around)."""
    h = float(np.mean(np.diff(t_s)))
    n = 4 * len(base)
    f = np.fft.rfftfreq(n, h)
    tf = np.ones(f.size, complex)
    tf[1:] = transfer(f[1:])
    return np.fft.irfft(np.fft.rfft(base, n) * tf, n)[: len(base)]


def welch_h1(t_s, surface, base, nperseg: int) -> tuple[np.ndarray, np.ndarray]:
    """(frequency [Hz], |H1|) as master.analysis.site.transfer_function estimates it."""
    from .site import transfer_function

    tf = transfer_function(t_s, surface, base, nperseg=nperseg)
    return np.asarray(tf["frequency_hz"]), np.asarray(tf["amplitude"])


def welch_segments(n_samples: int, nperseg: int) -> int:
    """The segments Welch's estimate averages (scipy's default: half-overlapping)."""
    step = nperseg - nperseg // 2
    return max(1, 1 + (n_samples - nperseg) // step)


def h1_random_error(coherence: float, segments: int) -> float:
    """The normalised random error of |H1| at a bin, sqrt(1 - coh) / (sqrt(coh) sqrt(2 n)) for the
    ordinary coherence coh over n averages (Bendat and Piersol, Random Data, 4th ed., Table 9.6;
    the overlapping segments counted as independent: the error is a lower bound)."""
    c = min(max(float(coherence), 1e-12), 1.0)
    return float(np.sqrt(1.0 - c) / (np.sqrt(c) * np.sqrt(2.0 * segments)))


def model_peaks(layers, f_max_hz: float, n_max: int = 2) -> list[float]:
    """The model's first ``n_max`` resonance frequencies [Hz] from its exact |H| on a fine grid."""
    f = np.linspace(0.5, f_max_hz, int(f_max_hz * 50))
    amp = np.abs(pystrata_transfer(f, layers))
    return [float(r["frequency_hz"]) for r in resonances(f, amp, np.ones_like(f), n_max=n_max)]


def layers_from_static(intervals, height_m: float, density: float, zeta: float) -> list[tuple]:
    """The column pystrata is given: one layer per static-test interval (bottom-up intervals
    with v_s, from master.analysis.column.static_shear), top first, the top one reaching the free
    surface at ``height_m`` (the surface band's centre lies below it), each of ``density`` and
    damping ``zeta``."""
    top_down = [iv for iv in intervals if iv.get("v_s_m_s")][::-1]
    out = []
    for k, iv in enumerate(top_down):
        top = height_m if k == 0 else iv["top_m"]
        out.append((top - iv["bottom_m"], iv["v_s_m_s"], zeta, density))
    return out


def against_pystrata(t_s, base, forced, nperseg: int, dem_h1: dict, dem_resonances: list, layers_of,
                     zeta: float, zeta_ci: tuple, f_max_hz: float) -> dict:  # fmt: skip
    """pystrata's prediction of the DEM column's transfer function, and how it compares.

    ``layers_of(zeta)`` gives pystrata's layers (:func:`layers_from_static`); ``dem_h1`` the
    DEM's (frequency_hz, amplitude, coherence) and ``dem_resonances`` its resonances (dicts
    with frequency_hz, coherent), both from the noise test over ``forced`` with ``nperseg``.
    f1 and f2 of pystrata's exact |H| against the DEM's (within 5 %); the DEM's peak |H1| at f1
    against the range pystrata's H1 (the same estimator) spans over the damping's 95 % interval."""
    t = np.asarray(t_s)
    base = np.asarray(base, dtype=float)

    def h1(z):
        surface = filtered(t, base, lambda f: pystrata_transfer(f, layers_of(z)))
        return welch_h1(t[forced], surface[forced], base[forced], nperseg)

    f, predicted = h1(zeta)
    _, at_lo = h1(zeta_ci[0])  # less damping: the taller peak
    _, at_hi = h1(zeta_ci[1])
    f_dem = np.asarray(dem_h1["frequency_hz"], dtype=float)
    amp_dem = np.asarray(dem_h1["amplitude"], dtype=float)
    model_f = model_peaks(layers_of(zeta), f_max_hz)
    # in order, a peak whose own bin's coherence falls short included (its place is f1's)
    dem_f = [r["frequency_hz"] for r in dem_resonances][: len(model_f)]
    freqs = []
    for k, (fd, fm) in enumerate(zip(dem_f, model_f, strict=False), start=1):
        freqs.append({"mode": k, "dem_hz": fd, "pystrata_hz": fm, "relative_difference": fd / fm - 1.0,
                      "within_5_percent": abs(fd / fm - 1.0) <= 0.05})  # fmt: skip
    near = np.abs(f_dem - dem_f[0]) <= 3.0 * (f_dem[1] - f_dem[0]) if dem_f else np.zeros(f_dem.size, bool)
    peak_dem, error = None, None
    if near.any():
        k = int(np.flatnonzero(near)[np.argmax(amp_dem[near])])
        peak_dem = float(amp_dem[k])
        coh = float(np.asarray(dem_h1["coherence"], dtype=float)[k])
        error = h1_random_error(coh, welch_segments(int(np.count_nonzero(forced)), nperseg))
    window = np.abs(f - dem_f[0]) <= 3.0 * (f[1] - f[0]) if dem_f else np.zeros(f.size, bool)
    lo, mid, hi = (float(a[window].max()) if window.any() else None for a in (at_hi, predicted, at_lo))
    if lo is not None and lo > hi:  # a peak narrower than its bin: H1 averages H's phase across it,
        lo, hi = hi, lo  # so its height need not grow as the damping falls
    known = peak_dem is not None and lo is not None
    wide = [lo * (1.0 - 2.0 * error), hi * (1.0 + 2.0 * error)] if known and error is not None else None
    peak = {
        "dem": peak_dem,
        "pystrata": mid,
        "relative_difference": peak_dem / mid - 1.0 if known and mid else None,
        "pystrata_range_over_damping_ci": [lo, hi],
        "inside_damping_ci": bool(known and lo <= peak_dem <= hi),
        "dem_h1_random_error": error,
        "pystrata_range_with_the_h1_error": wide,
        "inside": bool(wide is not None and wide[0] <= peak_dem <= wide[1]),
    }
    return {
        "frequencies": freqs,
        "peak_h1": peak,
        "damping_ratio": zeta,
        "damping_ratio_ci95": list(zeta_ci),
        "layers_top_down": [
            {"thickness_m": a, "v_s_m_s": b, "damping_ratio": c, "density_kg_m3": d}
            for a, b, c, d in layers_of(zeta)
        ],  # fmt: skip
        "h1": {
            "frequency_hz": f.tolist(),
            "pystrata": predicted.tolist(),
            "pystrata_low_damping": at_lo.tolist(),
            "pystrata_high_damping": at_hi.tolist(),
        },  # fmt: skip
        "modulus_model": "seed: G (1 + 2 i zeta), as ours",
        "how": "pystrata LinearElasticCalculator, rigid base, input within at the base, output at the free "
        "surface; its transfer function applied to the base record the DEM saw and estimated by Welch's "
        "H1 with the DEM's segments",
    }
