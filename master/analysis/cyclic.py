"""Stress-strain loops of a column shaken horizontally at one frequency: each interval's secant
shear modulus and damping ratio against its shear strain, as a downhole array reads them.

The column's own records give both halves of each loop (Zeghal and Elgamal, J. Geotech. Eng.
120(6), 1994): the shear stress at a depth drives the column above it, tau(z) = -rho
int_z^H a(s) ds (minus its inertia), with the absolute horizontal acceleration a linear
between the measuring points (the base, the layer-interface probes, the surface band; the
band's up to the free surface at H), and the shear strain of an interval is its relative
displacement over its thickness. Over whole cycles of the steady window, at the drive's
frequency f:

- the amplitudes tau_a, gamma_a of the first harmonic (least squares, with a mean and a line);
- the secant shear modulus G = tau_a / gamma_a;
- the damping ratio D = W_D / (4 pi W_S) from the loop itself, W_D its area per cycle (the
  energy dissipated), W_S = tau_a gamma_a / 2 (the lab definition, ASTM D3999);
- the interval's mean effective stress at its middle, sigma_m = sigma_v (1 + 2 K0) / 3, with
  sigma_v = rho g (H - z) and K0 the settled deposit's (as Darendeli's curves take it).
"""

import math

import numpy as np

MIN_CYCLES = 2


def _harmonic(t, y, f):
    """The complex amplitude of y at frequency f (least squares with a mean and a line)."""
    w = 2.0 * math.pi * f
    a = np.column_stack([np.cos(w * t), np.sin(w * t), np.ones_like(t), t - t.mean()])
    c, *_ = np.linalg.lstsq(a, y, rcond=None)
    return complex(c[0], -c[1]), a[:, 2:] @ c[2:]


def stress_strain(t_s, heights_m, accelerations, displacements, height_m: float, density: float,
                  frequency_hz: float, t_from_s: float, k0: float | None = None,
                  gravity: float = 9.81, acceleration_lag_s: float = 0.0) -> dict | None:  # fmt: skip
    """Each interval's loop between measuring points at ``heights_m`` (bottom up, the base at
    0), from their absolute horizontal ``accelerations`` [m/s2] and ``displacements`` [m]
    (one array each, same order), over the whole cycles after ``t_from_s``; None with fewer
    than MIN_CYCLES cycles there. Intervals bottom up: strain amplitude, stress amplitude [Pa],
    secant G [Pa], damping ratio, mid-height, vertical and mean effective stress [Pa].

    ``acceleration_lag_s``: how far the accelerations lag the displacements. The soil FMU's are
    means over the communication step h ending at the sample, so they are the acceleration of
    h / 2 before it (exactly, for a harmonic, with an amplitude sinc(w h / 2) that is 1 to
    w^2 h^2 / 24): uncorrected, 20 Hz at h = 0.5 ms reads as a phase lag of 1.8 degrees, a
    damping ratio of -1.6 %. The strain is read at the stress's instants."""
    t = np.asarray(t_s, dtype=float)
    z = np.asarray(heights_m, dtype=float)
    acc = np.array([np.asarray(a, dtype=float) for a in accelerations])
    disp = np.array([np.asarray(u, dtype=float) for u in displacements])
    period = 1.0 / frequency_hz
    cycles = math.floor((t[-1] - t_from_s) / period + 1e-9)
    if cycles < MIN_CYCLES:
        return None
    use = (t > t[-1] - cycles * period + 1e-12) & (t <= t[-1])
    t, acc, disp = t[use], acc[:, use], disp[:, use]
    h = float(height_m)
    out = []
    for k in range(z.size - 1):
        mid = 0.5 * (z[k] + z[k + 1])
        # the shear stress on the plane at mid: the column above is driven by it, so it is
        # minus that column's inertia per unit area [Pa], every sample
        tau = -density * _integral_above(mid, z, acc, h)
        gamma = (disp[k + 1] - disp[k]) / (z[k + 1] - z[k])
        if acceleration_lag_s:  # the strain at the instants the stress is of
            gamma = np.interp(t - acceleration_lag_s, t, gamma)
        tau_c, tau_trend = _harmonic(t, tau, frequency_hz)
        gam_c, gam_trend = _harmonic(t, gamma, frequency_hz)
        tau_a, gam_a = abs(tau_c), abs(gam_c)
        # the work done on the interval per cycle, the closed integral of tau d gamma over whole
        # cycles (the trends out): the loop's area, positive where it dissipates (the stress
        # leading); a loop run the other way is not damping and is kept negative, so it shows
        x, y = gamma - gam_trend, tau - tau_trend
        w_d = float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x))) / cycles  # the trapezoid rule
        w_s = 0.5 * tau_a * gam_a
        sigma_v = density * gravity * (h - mid)
        out.append({
            "bottom_m": float(z[k]), "top_m": float(z[k + 1]), "mid_m": float(mid),
            "shear_strain_amplitude": gam_a, "shear_stress_amplitude_pa": tau_a,
            "secant_shear_modulus_pa": tau_a / gam_a if gam_a > 0 else None,
            "damping_ratio": w_d / (4.0 * math.pi * w_s) if w_s > 0 else None,
            "phase_lag_deg": math.degrees(np.angle(tau_c / gam_c)) if gam_a > 0 else None,
            "vertical_stress_pa": sigma_v,
            "mean_effective_stress_pa": sigma_v * (1.0 + 2.0 * k0) / 3.0 if k0 is not None else None,
        })  # fmt: skip
    return {"frequency_hz": frequency_hz, "cycles": cycles, "window_s": [float(t[0]), float(t[-1])],
            "density_kg_m3": density, "k0": k0, "intervals": out}  # fmt: skip


def _integral_above(z0: float, z: np.ndarray, acc: np.ndarray, h: float) -> np.ndarray:
    """int_z0^H a(s) ds per sample, a linear between the points z (acc rows) and constant from
    the top point to H."""
    pts = np.concatenate([z, [h]]) if h > z[-1] else z
    vals = np.concatenate([acc, acc[-1:]]) if h > z[-1] else acc
    total = np.zeros(acc.shape[1])
    for k in range(pts.size - 1):
        lo, hi = max(pts[k], z0), pts[k + 1]
        if hi <= lo:
            continue
        span = pts[k + 1] - pts[k]

        def at(s, k=k, span=span):
            w = (s - pts[k]) / span
            return (1.0 - w) * vals[k] + w * vals[k + 1]

        total += 0.5 * (at(lo) + at(hi)) * (hi - lo)
    return total


def column_records(t_s, signals: dict, geometry: dict):
    """(heights, accelerations, displacements) of a horizontal run's measuring points, bottom
    up - the base, the probes, the surface band - or None where the run has no probes."""
    heights = [float(x) for x in geometry.get("probe_heights_m") or []]
    if not heights or "surface_band_height_m" not in geometry:
        return None
    names = [f"probe{k}" for k in range(1, len(heights) + 1)]
    try:
        acc = [signals["base_acceleration_x"], *(signals[f"{n}_acceleration_x"] for n in names),
               signals["surface_acceleration_x"]]  # fmt: skip
        disp = [signals["base_displacement_x"], *(signals[f"{n}_displacement_x"] for n in names),
                signals["surface_displacement_x"]]  # fmt: skip
    except KeyError:
        return None
    return [0.0, *heights, float(geometry["surface_band_height_m"])], acc, disp
