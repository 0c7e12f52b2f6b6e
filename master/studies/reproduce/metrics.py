"""The trend table's numbers: from one bedrock-driven run and one run per preset, each row's
value over the whole run or the steady window; over packing seeds, each row's mean and 95 %
confidence interval and whether its sign is resolved."""

import numpy as np

from master.analysis.signals import fourier_ratio_at
from master.analysis.stats import mean_ci

from .scenario import COLUMN_RATIOS, PRESETS, TOP, excitation_hz


def _window(result, t_from):
    t = np.asarray(result.time_s)
    return slice(None) if t_from is None else slice(int(np.searchsorted(t, t_from - 1e-12)), None)


def peak(result, key, t_from=None):
    """Peak |signal| of a run, over the whole run or from ``t_from``."""
    return float(np.max(np.abs(np.asarray(result.signals[key])[_window(result, t_from)])))


def spectral_ratio_at(result, f_hz, t_from=None):
    """Fourier ratio surface/bedrock at ``f_hz``, over the whole run or from ``t_from``."""
    sig, w = result.signals, _window(result, t_from)
    return fourier_ratio_at(
        np.asarray(result.time_s)[w],
        np.asarray(sig["surface_acceleration"])[w],
        np.asarray(sig["bedrock_acceleration"])[w],
        f_hz,
    )


def pct(a, b):
    """Change from ``b`` to ``a`` in percent of ``b``."""
    return 100.0 * (a - b) / b


def trend_rows(runs: dict, duration: float, t_from: float | None = None) -> dict:
    """The trend table's numbers from one bedrock run and one run per preset; peaks over
    [t_from, end] (None: the whole run)."""
    d = runs["dense"]

    def pk(result, key):
        return peak(result, key, t_from)

    col_peaks = [pk(d, f"column_ah{r:.1f}/{TOP}.displacement") for r in COLUMN_RATIOS]
    b = runs["bedrock"]
    return {
        "amplification_peak_surface_over_bedrock": {
            p: pk(runs[p], "surface_acceleration") / pk(runs[p], "bedrock_acceleration") for p in PRESETS
        },
        "amplification_fourier_at_20hz": {
            p: spectral_ratio_at(runs[p], excitation_hz(), t_from) for p in PRESETS
        },
        "column_tip_peak_displacement_vs_ah_m": dict(
            zip([f"{r:.1f}" for r in COLUMN_RATIOS], col_peaks, strict=True)
        ),
        "column_displacement_grows_with_ah": bool(np.all(np.diff(col_peaks) > 0)),
        "frame_damaged_vs_intact_bedrock_pct": pct(
            pk(b, f"frame_damaged/{TOP}.displacement"), pk(b, f"frame_intact/{TOP}.displacement")
        ),
        "frame_acc_damaged_vs_intact_bedrock_pct": pct(
            pk(b, f"frame_damaged/{TOP}.acceleration"), pk(b, f"frame_intact/{TOP}.acceleration")
        ),
        "frame_damaged_vs_intact_surface_pct": pct(
            pk(d, f"frame_damaged/{TOP}.displacement"), pk(d, f"frame_intact/{TOP}.displacement")
        ),
        "surface_vs_bedrock_signal_damaged_frame_pct": pct(
            pk(d, f"frame_damaged/{TOP}.displacement"), pk(b, f"frame_damaged/{TOP}.displacement")
        ),
        "dense_vs_loose_pct": pct(
            pk(d, f"frame_damaged/{TOP}.displacement"),
            pk(runs["loose"], f"frame_damaged/{TOP}.displacement"),
        ),
        "frequencies_hz": d.info.get("frequencies_hz", {}),
        "deposit": {
            p: {k: runs[p].info.get(k) for k in ("n_grains", "mass_model", "settled_height_m", "dem_dt_s")}
            for p in PRESETS
        },
        "duration_s": duration,
        "wall_s": {k: r.wall_s for k, r in runs.items()},
    }


STEADY_KEYS = (
    "amplification_peak_surface_over_bedrock", "amplification_fourier_at_20hz",
    "column_tip_peak_displacement_vs_ah_m", "column_displacement_grows_with_ah",
    "frame_damaged_vs_intact_bedrock_pct", "frame_acc_damaged_vs_intact_bedrock_pct",
    "frame_damaged_vs_intact_surface_pct", "surface_vs_bedrock_signal_damaged_frame_pct",
    "dense_vs_loose_pct",
)  # fmt: skip

# Trend rows and the value their sign is judged against (a ratio against 1, a change against 0).
SEEDED_ROWS = (
    ("motion amplifies bedrock -> surface, peak acc. ratio, {p}", "amplification_peak_surface_over_bedrock",
     PRESETS, 1.0, "> 1"),
    ("Fourier ratio surface/bedrock at 20 Hz, {p}", "amplification_fourier_at_20hz", PRESETS, 1.0, "> 1"),
    ("frame damaged vs intact, peak top disp., surface signal [%]", "frame_damaged_vs_intact_surface_pct",
     None, 0.0, "+32.33 %"),
    ("damaged frame: surface-driven vs bedrock-driven peak disp. [%]",
     "surface_vs_bedrock_signal_damaged_frame_pct", None, 0.0, "larger"),
    ("dense vs loose, damaged frame peak disp. [%]", "dense_vs_loose_pct", None, 0.0, "+30.61 %"),
)  # fmt: skip


DENSITY_KEYS = ("packing_fraction", "void_ratio", "coordination_number")


def density_of(deposits: list) -> dict:
    """Mean +- 95 % CI over seeds of the presets' measured bulk state (soil_fmu.measure)."""
    found = [d for d in deposits if d]
    out = {}
    for k in DENSITY_KEYS:
        values = [float(d[k]) for d in found if d.get(k) is not None]
        out[k] = {**mean_ci(values), "values": values}
    return out


def seeded_rows(per_seed: list[dict], suffix: str) -> list[dict]:
    """Mean +- CI over seeds of each trend row, and whether its sign is resolved."""
    rows = []
    for text, key, sub, ref, paper in SEEDED_ROWS:
        for part in sub or [None]:
            values = [r[key][part] if part else r[key] for r in per_seed]
            s = mean_ci(values)
            resolved = s["ci_low"] is not None and (s["ci_low"] > ref or s["ci_high"] < ref)
            rows.append({"trend": text.format(p=part) + suffix, "paper": paper, "reference": ref, **s,
                         "resolved": bool(resolved), "values": values})  # fmt: skip
    col = np.array(
        [[r["column_tip_peak_displacement_vs_ah_m"][f"{a:.1f}"] for a in COLUMN_RATIOS] for r in per_seed]
    )
    for i in range(len(COLUMN_RATIOS) - 1):
        s = mean_ci(col[:, i + 1] - col[:, i])
        # resolved either way, as every other row: a CI below 0 is a resolved shrink (the table
        # says "yes (< 0)"), not "CI contains 0"
        resolved = s["ci_low"] is not None and (s["ci_low"] > 0 or s["ci_high"] < 0)
        step = f"{COLUMN_RATIOS[i]:.1f} -> {COLUMN_RATIOS[i + 1]:.1f}"
        rows.append({"trend": f"column tip peak disp. change, a/h {step} [m] (dense){suffix}",
                     "paper": "grows", "reference": 0.0, **s, "resolved": bool(resolved),
                     "values": list(col[:, i + 1] - col[:, i])})  # fmt: skip
    return rows
