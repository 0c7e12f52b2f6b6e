"""A run's results: results.csv (units in the header), summary.json and the plots, written and
read back (the folder itself, its scene.toml and run.json: :mod:`master.output.folder`)."""

import json
from pathlib import Path

import numpy as np

from master.analysis.column import resonance_summary, ring_down_summary
from master.analysis.signals import peak, rms, unit_of
from master.analysis.site import MIN_SAMPLES, depth_profile, site_response, steady_from, window_metrics
from sandframe_common.atomic import atomic_write
from sandframe_common.broadband import BROADBAND_KINDS, taper_s
from sandframe_common.errors import ConfigError
from sandframe_common.motion import ramp_seconds

from .plots import plot_run, plot_site


def finite_or_none(x):
    """JSON has no NaN or infinity: a non-finite number is written as null."""
    if isinstance(x, float | np.floating):
        return float(x) if np.isfinite(x) else None
    if isinstance(x, dict):
        return {k: finite_or_none(v) for k, v in x.items()}
    if isinstance(x, list | tuple | np.ndarray):
        return [finite_or_none(v) for v in x]
    return x


def summary(result) -> dict:
    """summary.json of a run: completeness (never complete with a NaN), peaks, RMS, site response, steady
    window."""
    peaks = {s: peak(v) or 0.0 for s, v in result.signals.items()}
    rms_ = {s: rms(v) or 0.0 for s, v in result.signals.items()}
    bad = [s for s, v in result.signals.items() if not np.isfinite(v).all()]
    complete, message = result.complete, result.message
    if complete and bad:  # never "complete" with a NaN in it, whoever produced it
        complete, message = False, f"signal {bad[0]} has non-finite values"
    if (
        complete
        and result.time_s.size
        and result.time_s[-1] < result.plan.n_steps * result.plan.step_s * (1 - 1e-9)
    ):
        complete, message = False, f"the run ended at t = {result.time_s[-1]:.6g} s"
    out = {
        "scene": result.plan.name,
        "complete": complete,
        "interrupted": bool(getattr(result, "interrupted", False)),
        "message": message,
        "warnings": list(result.plan.warnings),
        "duration_s": float(result.time_s[-1]) if result.time_s.size else 0.0,
        "step_s": result.plan.step_s,
        "order": result.plan.order,
        "wall_s": result.wall_s,
        "fmus": result.instantiated,
        "peak": peaks,
        "rms": rms_,
        **result.info,
    }
    if "surface_acceleration" in peaks and peaks.get("bedrock_acceleration"):
        out["amplification_peak_surface_over_bedrock"] = (
            peaks["surface_acceleration"] / peaks["bedrock_acceleration"]
        )
    site = site_summary(result.time_s, result.signals, result.plan.analysis, geometry=result.info,
                        rest_from_s=broadband_rest_from(result.plan))  # fmt: skip
    if site is not None:
        out["site_response"] = site
    out.update(start_and_steady(result, first_resonance(site)))
    if result.plan.bedrock_x is not None:
        out["horizontal"] = horizontal_summary(result)
    sway = sway_summary(result)
    if sway:
        out["sway"] = sway
    return finite_or_none(out)


def sway_summary(result) -> dict:
    """Per structure that swayed: the peak drift ratio between consecutive output nodes (the
    interstorey drift of a frame: |u_j - u_{j-1}| / (h_j - h_{j-1}), the base below node 1),
    the top's peak sway and the peak base shear. Empty where nothing swayed."""
    heights = result.info.get("node_heights_m") or {}
    out = {}
    for label, h in heights.items():
        prefix = "" if label == "structure" else f"{label}/"
        disp = [result.signals.get(f"{prefix}node{j}.displacement_x") for j in range(1, len(h) + 1)]
        if any(d is None for d in disp) or not any(np.any(d) for d in disp):
            continue
        below, h_below, drift = np.zeros_like(disp[0]), 0.0, []
        for d, hj in zip(disp, h, strict=True):
            drift.append(float(np.max(np.abs(d - below))) / (hj - h_below) if hj > h_below else None)
            below, h_below = d, hj
        shear = result.signals.get(f"{prefix}base_shear_force")
        out[label] = {
            "node_heights_m": list(h),
            "peak_drift_ratio": drift,
            "peak_top_displacement_x_m": float(np.max(np.abs(disp[-1]))),
            "peak_base_shear_n": None if shear is None else float(np.max(np.abs(shear))),
        }
    return out


def horizontal_summary(result) -> dict:
    """The horizontal component of a run: how its base motion started, the base the soil used and
    its slip (the lowest free grains against the base), the surface's amplification, and the
    site response (transfer function, PSA, Arias, resonances) of surface_acceleration_x over
    base_acceleration_x."""
    t, sig, plan = result.time_s, result.signals, result.plan
    b = plan.bedrock_x
    out = {"bedrock_start": motion_start(b), "base_contact": result.info.get("base_contact")}
    if "fixed_grains" in result.info:
        out["fixed_grains"] = result.info["fixed_grains"]
    slip, base = sig.get("base_slip_x"), sig.get("base_displacement_x")
    if slip is not None and slip.size:
        out["base_slip_m"] = {
            "peak": peak(slip), "rms": rms(slip), "end": float(slip[-1]),
            "peak_over_base_peak_displacement": (peak(slip) / peak(base)) if base is not None and peak(base)
            else None,
        }  # fmt: skip
    ps, pb = (
        peak(sig.get("surface_acceleration_x", np.zeros(0))),
        peak(sig.get("base_acceleration_x", np.zeros(0))),
    )
    if ps is not None and pb:
        out["amplification_peak_surface_over_bedrock"] = ps / pb
    rest = broadband_rest_from(plan, b)
    names = {"surface": "surface_acceleration_x", "bedrock": "base_acceleration_x", "axis": "x"}
    site = site_summary(t, sig, plan.analysis, geometry=result.info, rest_from_s=rest, **names)
    if site is not None:
        out["site_response"] = site
    loops = cyclic_loops(t, sig, result.info, b, plan.step_s)
    if loops is not None:
        out["stress_strain"] = loops
    return out


def cyclic_loops(t_s, signals: dict, info: dict, b: dict, step_s: float) -> dict | None:
    """Each interval's stress-strain loop (master.analysis.cyclic) of a run shaken horizontally
    by a harmonic with probes: over the whole cycles from two periods after the ramp; None for
    other runs."""
    from master.analysis.cyclic import column_records, stress_strain

    if b.get("kind") not in ("displacement", "velocity", "acceleration"):
        return None
    records = column_records(t_s, signals, info or {})
    deposit = (info or {}).get("deposit") or {}
    rho, height = deposit.get("bulk_density_kg_m3"), (info or {}).get("settled_height_m")
    if records is None or not rho or not height:
        return None
    f = float(b["frequency_hz"])
    t_from = ramp_seconds(b["kind"], int(b.get("ramp_cycles", 0)), f) + 2.0 / f
    z, acc, disp = records
    # the soil FMU's accelerations are means over the step ending at the sample: h / 2 late
    return stress_strain(t_s, z, acc, disp, float(height), float(rho), f, t_from, k0=deposit.get("k0"),
                         acceleration_lag_s=0.5 * step_s)  # fmt: skip


def motion_start(b: dict) -> str:
    """How one axis's base motion starts, in words."""
    kind, cycles = b["kind"], int(b.get("ramp_cycles", 0))
    t_ramp = ramp_seconds(kind, cycles, float(b["frequency_hz"]))
    if kind in BROADBAND_KINDS:
        taper = taper_s(float(b["signal_duration_s"]), float(b["band_low_hz"]))
        return f"{kind.replace('_', ' ')} from rest (cosine taper over {taper:.4g} s)"
    if kind == "none":
        return "at rest (no motion along this axis)"
    return ("record" if kind == "record"
            else f"cosine ramp over {cycles} cycles ({t_ramp:.4g} s)" if cycles
            else "impulsive (the paper's closed form at t = 0)")  # fmt: skip


def first_resonance(site: dict | None) -> tuple | None:
    """(f1 [Hz], its damping ratio or None) from a site response's resonances in order: the one
    f1 a run reports, in the steady window as in the resonances. Its damping from the ring-down
    where the run has one, else from the half-power band; None without a coherent f1."""
    found = (site or {}).get("resonances") or {}
    modes = found.get("resonances") or []
    if not modes or not modes[0].get("coherent"):
        return None
    decay = found.get("free_decay") or {}
    zeta = decay.get("damping_ratio") or modes[0].get("damping_ratio_half_power")
    return float(modes[0]["frequency_hz"]), (float(zeta) if zeta else None)


def start_and_steady(result, first: tuple | None = None) -> dict:
    """How the bedrock motion started, and every metric over the steady window (its default
    start from ``first``, the run's f1 and damping: :func:`first_resonance`)."""
    b = result.plan.bedrock
    kind, cycles = b["kind"], int(b.get("ramp_cycles", 0))
    t_ramp = ramp_seconds(kind, cycles, float(b["frequency_hz"]))
    out = {"bedrock_start": motion_start(b)}
    t, sig = result.time_s, result.signals
    given = result.plan.analysis.get("steady_from_s")
    if t.size < 2 or not all(np.isfinite(v).all() for v in sig.values()):
        return out
    if given is not None:
        how = {"steady_from_s": float(given), "source": "[analysis] steady_from_s"}
        if given < t_ramp:
            how["note"] = f"the window starts inside the bedrock ramp ({t_ramp:.4g} s)"
            how["within_ramp"] = True
    elif (
        "surface_acceleration" in sig
        and "bedrock_acceleration" in sig
        and t.size >= 32
        and np.any(sig["bedrock_acceleration"] != 0)
    ):
        # one f1 everywhere: the resonances' first, or none (then the run's second half, said so)
        how = steady_from(t, sig["surface_acceleration"], sig["bedrock_acceleration"], t_ramp,
                          first=first or (None, None))  # fmt: skip
        how["source"] = "ramp + 3 / (2 pi f1 zeta1), f1 and zeta1 from site_response.resonances (in order)"
    else:
        return out
    if how["steady_from_s"] >= t[-1]:
        out["steady"] = {**how, "note": "the steady window is empty: the run ends before it starts"}
        return out
    out["steady"] = {**how, **window_metrics(t, sig, how["steady_from_s"])}
    profile = depth_profile(t, sig, result.info, how["steady_from_s"])
    if profile is not None:
        out["steady"]["depth_profile"] = profile
    return out


def broadband_rest_from(plan, b: dict | None = None) -> float | None:
    """When a broadband base motion (``b``, default [bedrock]) that stops before the run's end
    stops [s]: its ``signal_duration_s`` (the base at rest after it); None for other kinds, a
    signal that fills the run, or a run forked from a checkpoint (start_from: another clock)."""
    b = (plan.bedrock if b is None else b) or {}
    if b.get("kind") not in BROADBAND_KINDS or plan.start_from is not None:
        return None
    end = float(b.get("signal_duration_s", plan.duration_s))
    return end if end < plan.duration_s else None


def site_summary(t_s, signals: dict, analysis: dict, geometry: dict | None = None,
                 rest_from_s: float | None = None, surface: str = "surface_acceleration",
                 bedrock: str = "bedrock_acceleration", axis: str = "y") -> dict | None:  # fmt: skip
    """Transfer function, response spectra and Arias intensity of a run with soil (of the
    ``surface`` signal over the ``bedrock`` one: the vertical component by default), and its
    depth profile where ``geometry`` (the run's info: probe heights) says it measured one;
    None when the run has no surface and bedrock record, or one too short or not finite, or
    the bedrock never moved."""
    s, b = signals.get(surface), signals.get(bedrock)
    if (
        s is None
        or b is None
        or len(t_s) < MIN_SAMPLES
        or not (np.isfinite(s).all() and np.isfinite(b).all())
        or not np.any(b != 0)  # a base at rest: no site response to speak of
    ):
        return None
    site = site_response(
        t_s, s, b, damping=analysis.get("damping", 0.05), smoothing_b=analysis.get("smoothing_b")
    )
    profile = depth_profile(t_s, signals, geometry or {}, axis=axis) if all(
        np.isfinite(v).all() for v in signals.values()
    ) else None  # fmt: skip
    if profile is not None:
        site["depth_profile"] = profile
    if rest_from_s is not None and t_s[0] < rest_from_s < t_s[-1]:
        site["resonances"] = ring_down_summary(t_s, s, b, rest_from_s)
    else:
        site["resonances"] = resonance_summary(t_s, s, b)
    return site


def read_run(run_dir: Path) -> tuple[np.ndarray, dict[str, np.ndarray], dict]:
    """A finished run folder read back: (time [s], signals by name, summary). Refused with the
    folder and the reason when a file is missing, damaged, or results.csv does not reach the
    end summary.json records (a truncated or foreign file must not pass for the run)."""
    run_dir = Path(run_dir)

    def refuse(why):
        raise ConfigError(f"{str(run_dir)!r} is not a finished run folder ({why})")

    try:
        lines = (run_dir / "results.csv").read_text().splitlines()
        summ = json.loads((run_dir / "summary.json").read_text())
    except (OSError, ValueError, UnicodeDecodeError) as err:
        refuse(err)
    if not isinstance(summ, dict):
        refuse(f"summary.json holds a {type(summ).__name__}, not the run's summary")
    for key in ("duration_s", "step_s"):
        value = summ.get(key)
        if not isinstance(value, int | float) or isinstance(value, bool):
            refuse(f"summary.json's {key} is {value!r}, not a number")
    if not lines:
        refuse("results.csv is empty")
    header = lines[0].split(",")
    rows = []
    for lineno, line in enumerate(lines[1:], start=2):
        cells = line.split(",")
        if len(cells) != len(header):
            refuse(f"results.csv line {lineno} holds {len(cells)} values under a header of {len(header)}")
        try:
            rows.append([float(c) for c in cells])
        except ValueError:
            refuse(f"results.csv line {lineno} ({line[:60]!r}) holds a value that is not a number")
    table = np.array(rows, dtype=float).reshape(len(rows), len(header))
    end, step = summ.get("duration_s"), summ.get("step_s")
    if table.shape[0] == 0 or end is None or step is None or abs(table[-1, 0] - end) > 0.5 * step:
        last = table[-1, 0] if table.shape[0] else None
        refuse(f"results.csv ends at t = {last} s, but summary.json says the run reached {end} s")
    names = [h.rsplit(" [", 1)[0] for h in header]
    return table[:, 0], {n: table[:, k] for k, n in enumerate(names) if k > 0}, summ


def write_run(result, out_dir: Path, plots: bool = True) -> Path:
    """Write results.csv, summary.json and the plots of a run into ``out_dir`` (atomically)."""
    out_dir = Path(out_dir)
    names = list(result.signals)
    header = ",".join(["time [s]"] + [f"{s} [{unit_of(s)}]" for s in names])
    table = np.column_stack([result.time_s] + [result.signals[s] for s in names])
    atomic_write(
        out_dir / "results.csv",
        lambda p: np.savetxt(p, table, delimiter=",", header=header, comments="", fmt="%.10g"),
    )
    summ = summary(result)
    text = json.dumps(summ, indent=2, allow_nan=False)
    atomic_write(out_dir / "summary.json", lambda p: p.write_text(text))
    if plots and result.time_s.size > 1:
        plot_run(result, out_dir, summary=summ)
    return out_dir


def recompute_site_response(run_dir: Path, analysis: dict) -> tuple[dict, list[Path]]:
    """``sandframe report``: a finished run's site response (and depth profiles) computed again
    from its results.csv with ``analysis`` (damping, smoothing_b); summary.json and the site
    plots updated. Returns (site_response, the PNGs written)."""
    run_dir = Path(run_dir)
    try:
        t_s, signals, summ = read_run(run_dir)
    except ValueError as err:
        raise ConfigError(f"report: {err}") from None
    rest = (
        ((summ.get("site_response") or {}).get("resonances") or {}).get("free_decay", {}).get("rest_from_s")
    )
    site = site_summary(t_s, signals, analysis, geometry=summ, rest_from_s=rest)
    if site is None:
        raise ConfigError(
            f"report: {run_dir} has no finite surface and bedrock accelerations of at least {MIN_SAMPLES} "
            "samples (a site-response run records both)"
        )
    summ["site_response"] = site
    steady = summ.get("steady") or {}
    t_steady = steady.get("steady_from_s")
    if t_steady is not None and "depth_profile" in site:
        steady["depth_profile"] = depth_profile(t_s, signals, summ, t_steady)
    text = json.dumps(finite_or_none(summ), indent=2, allow_nan=False)
    atomic_write(run_dir / "summary.json", lambda p: p.write_text(text))
    pngs = plot_site(
        site, run_dir, summ.get("scene", run_dir.name), steady_profile=steady.get("depth_profile")
    )
    return site, pngs
