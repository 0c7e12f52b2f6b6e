"""``sandframe deposit SCENE``: a scene's deposit identified the way a lab identifies a soil
column on a shaking table, and drawn against its continuum counterpart.

Two soil-only runs through the soil FMU, on the scene's own deposit (its [soil]):

1. **A low-amplitude white-noise test**: band-limited white noise at the base (default 2-200 Hz,
   0.05 m/s2 RMS; the resonance amplifies it, so what is checked is the surface's peak: below
   half of g, no grain lifts off and the contacts stay in their small-strain regime - measured
   on the site_response deposit, f1 is 123.8, 123.5 and 119.2 Hz at 0.01, 0.05 and 0.3 m/s2 RMS,
   whose surface peaks are 0.03, 0.16 and 0.60 g), long enough for a fine frequency grid with many averages
   (default 8 s at 1 Hz resolution), then the base at rest for ``ring_down_s`` (default 1 s).
   H1 and coherence over the noise give the resonances in order and their damping
   (master.analysis.column): f1, f2, f3, then v_p = 4 H f1 (rigid base, free top, H the
   settled free-surface height) and the uniform viscoelastic continuum (v_p, zeta) fitted to
   |H1| over the coherent band; the ring-down after the noise gives f1's damping from its
   decay (free_decay_damping: a lightly damped column's half-power band is narrower than the
   bins a record of seconds gives).
2. **A pulse**: one period of a sine of base acceleration, a quarter of the travel time H / v_p
   long, recorded at the base, at each layer interface (the probes) and at the surface band;
   each point's delay behind the base (the peak of their cross-correlation over the incoming
   pulse, less the same run with the base at rest: a settled deposit keeps a small residual
   motion of its own), against height, gives v_p a second, independent way (its slope), and each
   interval's velocity - the layered continuum column built from them (with the fitted
   damping) is drawn too.

The constrained modulus is M = rho v_p^2, rho the bulk density the soil FMU measured
(soil_fmu.measure). Written: ``deposit.json`` and ``deposit.png`` in the output folder, with
the two runs' folders beside them.
"""

import json
import math
import sys
from pathlib import Path

import numpy as np

from master.analysis.column import (
    DAMPING_FROM_FIT,
    EXCITED_POWER,
    arrival_speed,
    continuum_transfer,
    free_decay_damping,
    identify_column,
    static_shear,
    travel_time,
)
from master.analysis.site import COHERENCE_MIN, transfer_function
from master.cosim.interrupt import interruptible
from master.cosim.run import run_cosim
from master.cosim.scene import Plan, plan_from_dict
from master.output.plots import plot_column_identification
from master.output.rundir import finite_or_none, write_run
from sandframe_common.atomic import atomic_write
from sandframe_common.errors import ConfigError, SimulationError

G = 9.81
SMALL_STRAIN_SURFACE_G = 0.5  # the surface's peak below half of g: contacts in their small-strain regime
DEFAULTS = {
    "duration_s": 8.0,
    "rms_m_s2": 0.05,
    "band_low_hz": 2.0,
    "band_high_hz": 200.0,
    "resolution_hz": 1.0,
    "ring_down_s": 1.0,
}
MAX_PROBE_INTERFACES = 9

# What the tests shake and read, by direction: 'y' the paper's vertical (P waves), 'x' the
# horizontal along the periodic width (SH waves).
DIRECTIONS = {
    "y": {"table": "bedrock", "surface": "surface_acceleration", "base": "bedrock_acceleration",
          "probe": "probe{k}_acceleration", "wave": "p", "words": "vertical (P waves)",
          "displacements": ("bedrock_displacement", "probe{k}_displacement", "surface_displacement"),
          "strain": "vertical strain"},
    "x": {"table": "bedrock_x", "surface": "surface_acceleration_x", "base": "base_acceleration_x",
          "probe": "probe{k}_acceleration_x", "wave": "s", "words": "horizontal (SH waves)",
          "displacements": ("base_displacement_x", "probe{k}_displacement_x", "surface_displacement_x"),
          "strain": "shear strain"},
}  # fmt: skip
# The static test's largest shear strain (at the base), of the column the resonance measured
STATIC_STRAIN = 5e-6
# The horizontal noise test's default RMS [m/s2]: the SH column's forced response is linear only
# at the smallest strains - on the site_response deposit its peak |H1| fell from pystrata's (the
# ring-down's damping) by +5, -9, -32 and -58 % at 0.01, 0.02, 0.05 and 0.1 m/s2 RMS (peak shear
# strains 2.9e-6, 5e-6, 1e-5, 1.7e-5), while f1 moved by 1.7 % (docs: the deposit in shear)
RMS_X_M_S2 = 0.01


def direction_of(direction: str) -> dict:
    """The DIRECTIONS entry, or the value refused by name."""
    if direction not in DIRECTIONS:
        raise ConfigError(
            f"direction = {direction!r} is not allowed: expected 'y' (vertical, P waves, the paper's) or "
            "'x' (horizontal, SH waves)"
        )
    return DIRECTIONS[direction]


def noise_plan(
    plan: Plan, duration_s: float, rms: float, band: tuple, seed: int, ring_down_s: float = 0.0,
    direction: str = "y",
) -> Plan:  # fmt: skip
    """The white-noise test of ``plan``'s deposit: soil only, probes on where layers allow;
    ``duration_s`` of noise along ``direction``, then the base at rest for ``ring_down_s``."""
    soil = dict(plan.soil)
    if 2 <= int(soil.get("n_layers", 4)) <= MAX_PROBE_INTERFACES + 1:
        soil["record_probes"] = True
    return plan_from_dict(
        {
            "run": {
                "duration_s": duration_s + ring_down_s,
                "step_s": plan.step_s,
                "max_grain_steps": plan.max_grain_steps,
            },
            DIRECTIONS[direction]["table"]: {
                "kind": "white_noise",
                "signal_duration_s": duration_s,
                "amplitude": rms,
                "band_low_hz": band[0],
                "band_high_hz": band[1],
                "noise_seed": seed,
            },  # fmt: skip
            "soil": soil,
        },
        name=f"{plan.name}-white-noise",
    )


PULSE_PEAK_M_S2 = 0.5  # well below g, and 10-100x the settled deposit's own residual motion


def pulse_plan(
    plan: Plan, record: Path, period_s: float, travel_s: float, peak: float, rest: bool = False,
    direction: str = "y",
) -> Plan:  # fmt: skip
    """The pulse test: one sine period of base acceleration along ``direction`` from ``record``,
    probes on; ``rest``: the same run with the base at rest (the deposit's own residual motion)."""
    step = period_s / 40.0
    n = max(10, int(math.ceil((2.0 * travel_s + period_s) / step)))
    soil = dict(plan.soil)
    if 2 <= int(soil.get("n_layers", 4)) <= MAX_PROBE_INTERFACES + 1:
        soil["record_probes"] = True
    t = np.linspace(0.0, period_s, 81)
    amp = 0.0 if rest else peak
    body = "\n".join(f"{x:.9g},{amp * math.sin(2 * math.pi * x / period_s):.9g}" for x in t)
    atomic_write(record, lambda p: p.write_text("time [s],acceleration [m/s2]\n" + body + "\n"))
    bedrock = {"kind": "record", "record_file": str(record), "record_pad": True}
    return plan_from_dict(
        {
            "run": {"duration_s": n * step, "step_s": step, "max_grain_steps": plan.max_grain_steps},
            DIRECTIONS[direction]["table"]: bedrock,
            "soil": soil,
        },
        name=f"{plan.name}-{'rest' if rest else 'pulse'}",
    )


def tilt_plan(plan: Plan, folder: Path, tilt_rad: float, f1_hz: float, rest: bool = False) -> Plan:
    """The static shear test: gravity tilted by ``tilt_rad`` about the column's axis (the base's
    frame accelerating at -g sin(theta) horizontally and g (1 - cos(theta)) vertically), raised
    over 10 periods of f1 by a half-cosine (no dynamic overshoot to speak of) and held for 40;
    ``rest``: the same run untilted (the settled deposit's own creep, subtracted)."""
    period = 1.0 / f1_hz
    ramp, hold = 10.0 * period, 40.0 * period
    step = min(plan.step_s, period / 20.0)
    n = int(math.ceil((ramp + hold) / step))
    t = np.linspace(0.0, ramp + hold, 401)
    shape = np.where(t < ramp, 0.5 * (1.0 - np.cos(np.pi * np.minimum(t / ramp, 1.0))), 1.0)
    scale = 0.0 if rest else 1.0
    g = float((plan.soil or {}).get("gravity_m_s2", 9.81))
    tables = {}
    for table, a in (("bedrock_x", -g * math.sin(tilt_rad)), ("bedrock", g * (1.0 - math.cos(tilt_rad)))):
        path = folder / f"tilt-{table}{'-rest' if rest else ''}.csv"
        body = "\n".join(f"{x:.9g},{scale * a * y:.9g}" for x, y in zip(t, shape, strict=True))
        atomic_write(path, lambda p, body=body: p.write_text("time [s],acceleration [m/s2]\n" + body + "\n"))
        tables[table] = {"kind": "record", "record_file": str(path), "record_pad": True}
    soil = dict(plan.soil)
    if 2 <= int(soil.get("n_layers", 4)) <= MAX_PROBE_INTERFACES + 1:
        soil["record_probes"] = True
    return plan_from_dict(
        {
            "run": {"duration_s": n * step, "step_s": step, "max_grain_steps": plan.max_grain_steps},
            **tables,
            "soil": soil,
        },
        name=f"{plan.name}-{'untilted' if rest else 'tilted'}",
    )


def _resolution_nperseg(n_samples: int, step_s: float, resolution_hz: float) -> int:
    """Welch segment for about ``resolution_hz`` bins, a power of two, at most a quarter record."""
    want = 2 ** int(round(math.log2(max(16.0, 1.0 / (resolution_hz * step_s)))))
    cap = 2 ** int(math.floor(math.log2(max(16, n_samples // 4))))
    return int(min(want, cap))


def _pin_soil_fmu(out_dir: Path) -> dict:
    """The soil FMU, built if stale, copied into the output folder and used for every run of
    this command. One process keeps the first instance's slave code (pythonfmu: one interpreter,
    one module per name), so an FMU rebuilt between two runs - by an edit, or by another
    process's `sandframe build-fmus` - would be read with the new variable numbering and run
    with the old code (seen: 'ramp_cycles is not a Real'). The copy also records what ran."""
    import shutil

    from master.fmu.build import SOIL, ensure_fmu

    pinned = out_dir / "fmus" / f"{SOIL.model_name}.fmu"
    source = ensure_fmu(SOIL)
    # whole or not at all, and a failure names the copy (a full disk named the project's own FMU
    # and left half of one in the output folder)
    atomic_write(pinned, lambda tmp: shutil.copyfile(source, tmp), make_parents=True)
    return {SOIL.model_name: str(pinned)}


def _run(plan: Plan, out_dir: Path, progress: bool, fmus: dict):
    with interruptible():  # Ctrl-C / SIGTERM: stop at a step boundary, the partial run kept
        res = run_cosim(plan, progress, fmus=fmus)
    folder = out_dir / plan.name
    folder.mkdir(parents=True, exist_ok=True)
    write_run(res, folder, plots=True)
    if res.interrupted:  # Ctrl-C or SIGTERM: the partial run is kept, marked incomplete; no deposit.json
        print(f"sandframe: deposit: {plan.name} interrupted at its partial run ({folder}); "
              "nothing identified", file=sys.stderr)  # fmt: skip
        raise KeyboardInterrupt
    if not res.complete:
        raise SimulationError(f"deposit: the run {plan.name} did not complete: {res.message} ({folder})")
    return res


BAND = (DEFAULTS["band_low_hz"], DEFAULTS["band_high_hz"])


def identify_deposit(plan: Plan, out_dir: Path, duration_s: float = DEFAULTS["duration_s"],
                     rms_m_s2: float | None = None, band=BAND,
                     resolution_hz: float = DEFAULTS["resolution_hz"], seed: int = 1, progress: bool = False,
                     ring_down_s: float = DEFAULTS["ring_down_s"], direction: str = "y") -> dict:  # fmt: skip
    """The tests on ``plan``'s deposit along ``direction`` ('y': vertical, P waves; 'x':
    horizontal, SH waves, with the static shear test besides); writes deposit.json and
    deposit.png into ``out_dir``."""
    axis = direction_of(direction)
    if rms_m_s2 is None:
        rms_m_s2 = RMS_X_M_S2 if direction == "x" else DEFAULTS["rms_m_s2"]
    if plan.soil is None:
        raise ConfigError(f"deposit: scene {plan.name!r} has no [soil]: nothing to identify")
    if not duration_s * band[0] >= 4.0:  # the noise's own check would name a key the user never wrote
        raise ConfigError(
            f"deposit: duration_s (--duration) = {duration_s:g} s is not allowed: expected at least 4 "
            f"periods of the band's lowest frequency, {band[0]:g} Hz (--band-low): {4.0 / band[0]:g} s"
        )
    if band[1] > 0.5 / plan.step_s:
        raise ConfigError(
            f"--band-high = {band[1]:g} Hz is not allowed: expected at most the Nyquist frequency "
            f"{0.5 / plan.step_s:g} Hz of the scene's run.step_s = {plan.step_s} s"
        )
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    fmus = _pin_soil_fmu(out_dir)
    noise_test = noise_plan(plan, duration_s, rms_m_s2, band, seed, ring_down_s, direction)
    noise = _run(noise_test, out_dir, progress, fmus)
    info, sig = noise.info, noise.signals
    deposit = info["deposit"]
    height = float(info["settled_height_m"])
    rho = deposit.get("bulk_density_kg_m3")
    t = noise.time_s
    forced = t <= duration_s  # H1 over the noise; the ring-down after it
    surface, base = np.asarray(sig[axis["surface"]]), np.asarray(sig[axis["base"]])
    nperseg = _resolution_nperseg(int(forced.sum()), plan.step_s, resolution_hz)
    tf = transfer_function(t[forced], surface[forced], base[forced], nperseg=nperseg)
    from scipy import signal

    _, pxx = signal.welch(base[forced], fs=1.0 / plan.step_s, nperseg=nperseg)
    excited = pxx >= EXCITED_POWER * float(pxx.max())
    ident = identify_column(tf["frequency_hz"], tf["amplitude"], tf["coherence"], height, rho, f_max=band[1],
                            excited=excited)  # fmt: skip
    if ident.get("f1_hz") and ring_down_s > 0:
        ident["free_decay"] = free_decay_damping(t, surface, ident["f1_hz"], duration_s)
        if ident["free_decay"]["damping_ratio"] is not None and "note" in ident:
            ident["note"] = ident["note"].replace(
                DAMPING_FROM_FIT, "damping is read from the ring-down after the noise (free_decay)"
            )
    surface_peak = float(np.max(np.abs(sig[axis["surface"]])))
    strain = test_strain(noise, axis, height, forced)
    small_strain = surface_peak < SMALL_STRAIN_SURFACE_G * G
    result = {
        "scene": plan.name,
        "direction": direction,
        "waves": axis["words"],
        "deposit": deposit,
        "white_noise": {
            "duration_s": duration_s,
            "ring_down_s": ring_down_s,
            "rms_m_s2": rms_m_s2,
            "band_hz": list(band),
            "seed": seed,
            "nperseg": nperseg,
            "resolution_hz": float(tf["frequency_hz"][1]),
            "peak_bedrock_m_s2": float(np.max(np.abs(sig[axis["base"]]))),
            "peak_surface_m_s2": surface_peak,
            "small_strain": small_strain,
            "strain": strain,
        },  # fmt: skip
        "identification": ident,
        "transfer_function": {
            k: np.asarray(tf[k]).tolist() for k in ("frequency_hz", "amplitude", "coherence")
        },
    }
    # A packing that is not stable under the run's contact law compacts as soon as it is shaken:
    # then the test measures a collapse, not a column (seen: the loose preset, settled with more
    # friction than it is shaken with, sank 71 mm of 1.9 m in the first second).
    settle = float(np.mean(sig["surface_displacement"][t >= 0.75 * t[-1]]))
    d_mean = float(deposit.get("mean_diameter_m") or 0.0)
    result["white_noise"]["surface_settlement_m"] = -settle
    if d_mean and -settle > 0.5 * d_mean:
        result["white_noise"]["collapsed"] = True
        result["white_noise"]["note"] = (
            f"the surface sank {-settle * 1e3:.3g} mm during the test (more than half a grain): the packing "
            "compacted under the test, so what was measured is not a small-strain column; a deposit "
            "settled with more friction than it is shaken with does this (settle_friction <= friction)"
        )
    elif not small_strain:
        result["white_noise"]["note"] = (
            f"the surface reached {surface_peak:.3g} m/s2, over half of g: the contacts left their "
            "small-strain regime (f1 falls with amplitude); use a smaller --rms"
        )
    v_4h = ident.get("v_p_from_4Hf1_m_s")
    if v_4h:
        travel = height / v_4h
        period = travel / 4.0
        record = out_dir / "pulse.csv"
        pulse = _run(pulse_plan(plan, record, period, travel, PULSE_PEAK_M_S2, direction=direction), out_dir,
                     progress, fmus)  # fmt: skip
        # The settled deposit is never quite still (residual motion of order 1e-3 m/s2 here): the
        # same run with the base at rest, subtracted, leaves the pulse's own response.
        still = out_dir / "rest.csv"
        rest = _run(
            pulse_plan(plan, still, period, travel, PULSE_PEAK_M_S2, rest=True, direction=direction), out_dir,
            progress, fmus,
        )  # fmt: skip
        pts = [("bedrock", 0.0, axis["base"])]
        heights = pulse.info.get("probe_heights_m") or []
        pts += [(f"probe{k + 1}", float(h), axis["probe"].format(k=k + 1)) for k, h in enumerate(heights)]
        pts.append(("surface band", float(pulse.info.get("surface_band_height_m", height)), axis["surface"]))
        # Each point's delay behind the base, over the incoming pulse only: until the reflection
        # from the free top reaches it (at the surface band the two coincide: one pulse, doubled).
        base = pulse.signals[axis["base"]]
        times = []
        for _, h, s in pts:
            t_max = max((2.0 * height - h) / v_4h, h / v_4h + 1.5 * period)
            times.append(travel_time(pulse.time_s, base, pulse.signals[s] - rest.signals[s], t_max))
        speed = arrival_speed([h for _, h, _ in pts], times)
        speed["points"] = [
            {"point": p, "height_m": h, "arrival_s": a} for (p, h, _), a in zip(pts, times, strict=True)
        ]
        speed["pulse_period_s"] = period
        d_mean = float(deposit.get("mean_diameter_m") or 0.0)
        # the pulse's wavelength in grains: at a few diameters a granular column is dispersive
        # (its short waves travel slower than its long ones; the resonance and a static test see
        # the long-wave limit)
        speed["wavelength_diameters"] = speed["v_p_m_s"] * period / d_mean if d_mean else None
        speed["constrained_modulus_pa"] = rho * speed["v_p_m_s"] ** 2 if rho else None
        result["pulse"] = speed
        fit = ident["continuum_fit"]
        f = np.asarray(tf["frequency_hz"])
        coh_ok = np.asarray(tf["coherence"]) > COHERENCE_MIN
        if fit.get("v_p_m_s") and all(v and v > 0 for v in speed["interval_v_p_m_s"]):
            # layered: each interval between measuring points a layer, top down, the fitted damping
            hs = [h for _, h, _ in pts]
            layers = [(hs[k + 1] - hs[k], speed["interval_v_p_m_s"][k], fit["damping_ratio"], rho)
                      for k in range(len(hs) - 1)][::-1]  # fmt: skip
            if height > hs[-1]:  # the surface band's centre lies below the free surface
                layers.insert(0, (height - hs[-1], speed["interval_v_p_m_s"][-1], fit["damping_ratio"], rho))
            model = np.abs(continuum_transfer(f, layers))
            amp = np.asarray(tf["amplitude"])
            use = coh_ok & (f > 0) & (f <= band[1]) & (amp > 0)
            result["layered_continuum"] = {
                "layers_top_down": [
                    {"thickness_m": a, "v_p_m_s": b, "damping_ratio": c} for a, b, c, _ in layers
                ],
                "rms_log10_ratio": float(np.sqrt(np.mean((np.log10(model[use]) - np.log10(amp[use])) ** 2))),
            }
    if direction == "x" and v_4h:
        result["static"] = _static_test(plan, out_dir, progress, fmus, v_4h, height, ident["f1_hz"], rho)
        pulse = result.get("pulse") or {}
        result["shear_wave_velocity"] = three_ways(
            v_4h,
            pulse.get("v_p_m_s"),
            result["static"].get("v_s_m_s"),
            rho,
            pulse.get("wavelength_diameters"),
        )
        # beside the P-wave results: the same deposit shaken vertically (the noise test alone)
        vertical = _run(noise_plan(plan, duration_s, rms_m_s2, band, seed, 0.0, "y"), out_dir, progress, fmus)
        sv = vertical.signals
        tf_p = transfer_function(vertical.time_s, sv["surface_acceleration"], sv["bedrock_acceleration"],
                                 nperseg=nperseg)  # fmt: skip
        ident_p = identify_column(tf_p["frequency_hz"], tf_p["amplitude"], tf_p["coherence"], height, rho,
                                  f_max=band[1], excited=excited)  # fmt: skip
        result["p_waves"] = p_beside_s(ident_p, v_4h)
        result["pystrata"] = _against_pystrata(
            result, noise, forced, nperseg, band, out_dir / "deposit_pystrata.png"
        )
    result = finite_or_none(result)
    plot_column_identification(result, out_dir / "deposit.png", wave=axis["wave"])
    if direction == "x":
        result = as_shear(result)
    text = json.dumps(result, indent=2, allow_nan=False)
    atomic_write(out_dir / "deposit.json", lambda p: p.write_text(text))
    return result


def test_strain(res, axis: dict, height: float, window) -> dict | None:
    """The test's strain between its measuring points (base, probes, surface band): each
    interval's displacement difference over its thickness, the settled deposit's slow creep
    (a straight line over the window) taken out; the peak and RMS over the intervals."""
    base_name, probe_name, surface_name = axis["displacements"]
    heights = [float(h) for h in res.info.get("probe_heights_m") or []]
    if not heights:
        return None
    z = [0.0, *heights, float(res.info.get("surface_band_height_m", height))]
    names = [base_name, *(probe_name.format(k=k + 1) for k in range(len(heights))), surface_name]
    t = res.time_s[window]
    u = [np.asarray(res.signals[n])[window] for n in names]
    peaks, rmss = [], []
    for k in range(len(z) - 1):
        e = (u[k + 1] - u[k]) / (z[k + 1] - z[k])
        e = e - np.polyval(np.polyfit(t, e, 1), t)
        peaks.append(float(np.max(np.abs(e))))
        rmss.append(float(np.sqrt(np.mean(e**2))))
    return {"what": axis["strain"], "peak": max(peaks), "rms": max(rmss), "peak_by_interval_bottom_up": peaks}


def _static_test(plan: Plan, out_dir: Path, progress, fmus, v_s: float, height: float, f1_hz: float, rho):
    """The static shear test (:func:`tilt_plan`): gravity tilted so that the base's strain is
    about STATIC_STRAIN for the resonance's v_s, the tilted run less the untilted one, averaged
    over the hold's second half; v_s from u(z) (master.analysis.column.static_shear)."""
    g = float((plan.soil or {}).get("gravity_m_s2", 9.81))
    a = STATIC_STRAIN * v_s**2 / height  # gamma(0) = a H / v_s^2
    tilt = math.asin(min(a / g, 0.5))
    tilted = _run(tilt_plan(plan, out_dir, tilt, f1_hz), out_dir, progress, fmus)
    still = _run(tilt_plan(plan, out_dir, tilt, f1_hz, rest=True), out_dir, progress, fmus)
    t = tilted.time_s
    hold = t >= t[-1] - 20.0 / f1_hz  # the hold's second half (it lasts 40 periods)

    def shear(res, name):
        return np.asarray(res.signals[name]) - np.asarray(res.signals["base_displacement_x"])

    names = [f"probe{k + 1}_displacement_x" for k in range(len(tilted.info.get("probe_heights_m") or []))]
    names.append("surface_displacement_x")
    z = [float(h) for h in tilted.info.get("probe_heights_m") or []]
    z.append(float(tilted.info.get("surface_band_height_m", height)))
    u = [float(np.mean((shear(tilted, n) - shear(still, n))[hold])) for n in names]
    wobble = [float(np.std((shear(tilted, n) - shear(still, n))[hold])) for n in names]
    out = static_shear(z, u, g * math.sin(tilt), height)
    out.update(
        tilt_deg=math.degrees(tilt),
        base_strain=g * math.sin(tilt) * height / v_s**2,
        hold_s=[float(t[hold][0]), float(t[-1])],
        displacement_std_over_hold_m=wobble,
        shear_modulus_pa=rho * out["v_s_m_s"] ** 2 if rho and out["v_s_m_s"] else None,
    )
    return out


def _against_pystrata(result: dict, noise, forced, nperseg: int, band, png: Path) -> dict:
    """The DEM column in pystrata's linear SH column (master.analysis.crosscheck), drawn into
    ``png``; said so where pystrata (the crosscheck extra) is not installed or the test gave no
    damping or velocity profile to give it."""
    try:
        import pystrata  # noqa: F401
    except ImportError:
        return {"note": "pystrata is not installed: pip install 'sandframe[crosscheck]' for the comparison"}
    from master.analysis.crosscheck import against_pystrata, layers_from_static
    from master.output.plots import plot_pystrata

    ident = result["identification"]
    decay = ident.get("free_decay") or {}
    zeta, ci = decay.get("damping_ratio"), decay.get("damping_ratio_ci95")
    intervals = (result.get("static") or {}).get("intervals") or []
    rho = ident.get("density_kg_m3")
    if not (zeta and ci and rho and any(iv.get("v_s_m_s") for iv in intervals)):
        return {"note": "no ring-down damping or static velocity profile to give pystrata (see the notes)"}
    height = float(ident["height_m"])
    out = against_pystrata(
        noise.time_s, noise.signals["base_acceleration_x"], forced, nperseg, result["transfer_function"],
        ident.get("resonances") or [], lambda z: layers_from_static(intervals, height, rho, z), zeta,
        tuple(ci), band[1],
    )  # fmt: skip
    out["shear_strain"] = result["white_noise"].get("strain")
    plot_pystrata(out, result["transfer_function"], png, f"{result['scene']}: the DEM column in pystrata")
    return out


def three_ways(v_resonance, v_pulse, v_static, rho, pulse_wavelength_diameters=None) -> dict:
    """The three shear-wave velocities side by side: their spread (largest over smallest, less
    1), whether they agree within 10 %, and where they do not, the likely reason; G = rho v_s^2
    of each."""
    ways = {"from_4Hf1_m_s": v_resonance, "from_pulse_m_s": v_pulse, "from_static_tilt_m_s": v_static}
    known = [v for v in ways.values() if v]
    spread = max(known) / min(known) - 1.0 if len(known) >= 2 else None
    out = {**ways, "spread": spread, "within_10_percent": spread is not None and spread <= 0.10}
    long_waves = [v for v in (v_resonance, v_static) if v]
    if spread is not None and spread > 0.10 and v_pulse and len(long_waves) == 2:
        agree = max(long_waves) / min(long_waves) - 1.0
        if agree <= 0.10 and v_pulse < min(long_waves):
            size = (
                f"{pulse_wavelength_diameters:.3g} grain diameters long, "
                if pulse_wavelength_diameters
                else ""
            )
            out["note"] = (
                f"the resonance and the static test (long waves: 4 H, and none) agree within {agree:.1%}; "
                f"the pulse, {size}travels slower: a granular column is dispersive at wavelengths of a few "
                "grains (its short waves are slower than its long ones)"
            )
    out["shear_modulus_pa"] = {
        k.replace("_m_s", ""): (rho * v**2 if rho and v else None) for k, v in ways.items()
    }
    return out


def p_beside_s(ident_p: dict, v_s: float) -> dict:
    """The vertical test's f1 and v_p beside the horizontal's v_s: v_s / v_p and the Poisson's
    ratio an isotropic elastic solid with those two velocities has, (r^2 - 2) / (2 (r^2 - 1)),
    r = v_p / v_s."""
    v_p = ident_p.get("v_p_from_4Hf1_m_s")
    out = {
        "f1_hz": ident_p.get("f1_hz"),
        "v_p_from_4Hf1_m_s": v_p,
        "constrained_modulus_from_4Hf1_pa": ident_p.get("constrained_modulus_from_4Hf1_pa"),
    }
    if v_p and v_s:
        r2 = (v_p / v_s) ** 2
        out["v_s_over_v_p"] = v_s / v_p
        out["poisson_ratio_isotropic"] = (r2 - 2.0) / (2.0 * (r2 - 1.0)) if r2 > 1.0 else None
    return out


def as_shear(obj):
    """A horizontal test's record in shear-wave words: the P-wave machinery's keys and notes
    (v_p, the constrained modulus M) renamed (v_s, the shear modulus G)."""

    def word(text: str) -> str:
        return (text.replace("v_p", "v_s").replace("constrained_modulus", "shear_modulus")
                .replace("M = rho", "G = rho"))  # fmt: skip

    if isinstance(obj, dict):  # the vertical test's record beside it keeps its words
        return {
            k if k == "p_waves" else word(k): v if k == "p_waves" else as_shear(v) for k, v in obj.items()
        }
    if isinstance(obj, list):
        return [as_shear(v) for v in obj]
    if isinstance(obj, str):
        return word(obj)
    return obj


def summary_lines(result: dict) -> list[str]:
    """What `sandframe deposit` prints (a horizontal test's in shear-wave words: v_s, G)."""
    ident = result["identification"]
    shear = result.get("direction") == "x"
    v, modulus, letter = ("v_s", "shear_modulus_pa", "G") if shear else ("v_p", "constrained_modulus_pa", "M")
    lines = [f"{result.get('waves', DIRECTIONS['y']['words'])}:"]
    wn = result["white_noise"]
    lines.append(
        f"white noise {wn['band_hz'][0]:g}-{wn['band_hz'][1]:g} Hz at {wn['rms_m_s2']:g} m/s2 RMS for "
        f"{wn['duration_s']:g} s, resolution {wn['resolution_hz']:.3g} Hz; surface peak "
        f"{wn['peak_surface_m_s2']:.3g} "
        f"m/s2 ({'small strain' if wn['small_strain'] else 'NOT small strain: over half of g'})"
    )
    for k, r in enumerate(ident.get("resonances", []), start=1):
        z = r["damping_ratio_half_power"]
        zeta = "not resolved" if z is None else f"{z:.3f}"
        lines.append(
            f"  f{k} = {r['frequency_hz']:.2f} Hz, |H1| {r['amplitude']:.3g}, coherence "
            f"{r['coherence']:.2f}, damping (half power) {zeta}"
        )
    if ident.get("f1_hz"):
        fit = ident["continuum_fit"]
        lines.append(
            f"  {v} = 4 H f1 = {ident[v + '_from_4Hf1_m_s']:.1f} m/s (H = {ident['height_m']:.3f} m)"
        )
        if fit.get(v + "_m_s"):
            lines.append(
                f"  uniform continuum fit: {v} {fit[v + '_m_s']:.1f} m/s, "
                f"damping {fit['damping_ratio']:.3f}, "
                f"agreement over the coherent band: {fit['rms_log10_ratio']:.3f} decades RMS"
            )
        decay = ident.get("free_decay")
        if decay and decay.get("damping_ratio") is not None:
            lo, hi = decay["damping_ratio_ci95"]
            cycles, f_d = decay["cycles"], decay["frequency_hz"]
            lines.append(
                f"  f1's ring-down after the noise: damping {decay['damping_ratio']:.4f} "
                f"+- {(hi - lo) / 2:.1g} (95 %), {cycles:.0f} cycles at {f_d:.2f} Hz"
            )
        elif decay:
            lines.append(f"  f1's ring-down: no damping read ({decay['note']})")
        if ident.get("f2_over_f1"):
            lines.append(f"  f2 / f1 = {ident['f2_over_f1']:.2f} (uniform continuum: 3)")
    if "pulse" in result:
        p = result["pulse"]
        lines.append(
            f"  pulse travel time: {v} {p[v + '_m_s']:.1f} m/s, intervals "
            + ", ".join("n/a" if x is None else f"{x:.0f}" for x in p[f"interval_{v}_m_s"])
            + " m/s (bottom up)"
        )
        if p.get(modulus):
            lines.append(f"  {letter} = rho {v}^2 = {p[modulus] / 1e6:.1f} MPa "
                         f"(rho = {ident['density_kg_m3']:.0f} kg/m3)")  # fmt: skip
    if "static" in result:
        st = result["static"]
        if st.get("v_s_m_s"):
            lines.append(
                f"  static shear (gravity tilted {st['tilt_deg']:.3g} deg, base strain "
                f"{st['base_strain']:.2g}): v_s {st['v_s_m_s']:.1f} m/s, profile against the uniform "
                f"column's: {st['shape_misfit']:.2f} RMS"
            )
    if "shear_wave_velocity" in result:
        w = result["shear_wave_velocity"]
        vals = ", ".join(f"{k[:-4].replace('_', ' ')} {x:.1f}" for k, x in w.items()
                         if k.endswith("_m_s") and x)  # fmt: skip
        verdict = (
            "within 10 %" if w["within_10_percent"] else "NOT within 10 % (see docs: the deposit in shear)"
        )
        spread = "n/a" if w["spread"] is None else f"{w['spread']:.1%}"
        lines.append(f"  v_s three ways: {vals} m/s; spread {spread}: {verdict}")
        if w.get("note"):
            lines.append(f"  note: {w['note']}")
    ps = result.get("pystrata") or {}
    if ps.get("frequencies"):
        fs = "; ".join(f"f{x['mode']} DEM {x['dem_hz']:.1f} / pystrata {x['pystrata_hz']:.1f} Hz "
                       f"({x['relative_difference']:+.1%})" for x in ps["frequencies"])  # fmt: skip
        pk = ps["peak_h1"]
        strain = (ps.get("shear_strain") or {}).get("peak")
        lines.append(
            f"  against pystrata (linear SH column, rigid base; peak shear strain {strain:.2g}): {fs}"
        )
        lo, hi = pk["pystrata_range_over_damping_ci"]
        wide = pk["pystrata_range_with_the_h1_error"] or [math.nan, math.nan]
        lines.append(
            f"    peak |H1| DEM {pk['dem']:.3g}, pystrata {pk['pystrata']:.3g} "
            f"({pk['relative_difference']:+.1%}; "
            f"{lo:.3g}..{hi:.3g} over the damping's 95 % interval, {wide[0]:.3g}..{wide[1]:.3g} with the DEM "
            f"H1's own 95 % error): {'inside' if pk['inside'] else 'OUTSIDE'}"
        )
    elif ps.get("note"):
        lines.append(f"  pystrata: {ps['note']}")
    pw = result.get("p_waves") or {}
    if pw.get("v_s_over_v_p"):
        lines.append(
            f"  beside the vertical test: v_p = 4 H f1 = {pw['v_p_from_4Hf1_m_s']:.1f} m/s "
            f"(f1 {pw['f1_hz']:.2f} Hz); v_s / v_p = {pw['v_s_over_v_p']:.3f}, Poisson's ratio "
            f"(isotropic) {pw['poisson_ratio_isotropic']:.3f}"
        )
    if "layered_continuum" in result:
        rms_log = result["layered_continuum"]["rms_log10_ratio"]
        lines.append(f"  layered continuum from the pulse: {rms_log:.3f} decades RMS")
    if ident.get("note"):
        lines.append(f"  note: {ident['note']}")
    if wn.get("note"):
        lines.append(f"  note: {wn['note']}")
    return lines
