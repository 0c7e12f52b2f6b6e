"""The paper's questions asked horizontally: the same structures on the same sand, shaken sideways.

The runs are the vertical table's (master.studies.reproduce.runner) with the base moving along x
instead of y: the frame sways (shear frame, storey cracks at the column base) and the column
bends (a cracked cantilever; its a/h sweep stops at 0.6, where the bending compliance stops).
The vertical base is still.

The input level. The paper's 20 Hz harmonic displacement, with a cosine ramp over 2 cycles (a
rough base moved impulsively would kick the deposit), at a peak base acceleration of 0.02 g:
the largest level at which every preset stays in its small-strain range. Measured on the
paper's deposit (python tools/horizontal_level.py; docs/results/horizontal-level): the loose
preset's peak mean shear strain is about 1e-5 at 0.01 g and 2e-5 at 0.02 g, then jumps to 1e-4 -
1e-3 from 0.03 g on (it starts to slide: a chaotic, seed-dependent response); dense and medium
stay near-linear to 0.05 g. Every run reports the strain it reached and the table warns where it
passed 1e-4 (in the DEM sand's modulus-reduction study G/G_max is below about 0.6 there).
"""

import json
import math
from pathlib import Path

import numpy as np

from master.analysis.stats import T_INTERVAL, mean_ci
from sandframe_common.atomic import atomic_write
from sandframe_common.errors import ConfigError, warn

from .metrics import pct, peak, spectral_ratio_at
from .scenario import COLUMN_RATIOS, PRESETS, TOP, excitation_hz, frames, paper_soil, step_s, structures
from .scenario import duration_s as example_duration_s

G = 9.80665
PEAK_ACCELERATION_G = 0.02
RAMP_CYCLES = 2
STRAIN_WARN = 1e-4
COLUMN_RATIOS_X = tuple(r for r in COLUMN_RATIOS if r <= 0.6 + 1e-12)


def bedrock_x() -> dict:
    """The horizontal input: the paper's frequency, a displacement of peak acceleration 0.02 g."""
    f = excitation_hz()
    amp = PEAK_ACCELERATION_G * G / (2.0 * math.pi * f) ** 2
    return {"kind": "displacement", "amplitude": amp, "frequency_hz": f, "ramp_cycles": RAMP_CYCLES}


def structures_x() -> dict[str, dict]:
    """The vertical table's frames and columns, the columns to a/h 0.6."""
    keep = {f"column_ah{r:.1f}" for r in COLUMN_RATIOS_X}
    return {k: v for k, v in structures().items() if k.startswith("frame") or k in keep}


def jobs(seeds: int, quick: bool, duration: float, n_grains, first_seed: int) -> dict:
    """The horizontal runs as study jobs: one on bedrock, one per (preset, seed)."""
    disp, acc = f"{TOP}.displacement_x", f"{TOP}.acceleration_x"
    # no [bedrock]: with [bedrock_x] alone the base is still vertically
    base = {"run": {"duration_s": duration, "step_s": step_s()}, "bedrock_x": bedrock_x()}
    soil_keep = ["surface_acceleration_x", "base_acceleration_x", "surface_displacement_x",
                 "base_displacement_x", disp, acc]  # fmt: skip
    on_bedrock = {**base, "outputs": {"signals": [disp, acc, "bedrock_acceleration_x"]}}
    out = {"bedrock": {"name": "bedrock-x", "data": on_bedrock, "variants": frames(), "base_dir": None}}
    deposit = paper_soil(quick, n_grains)
    for preset in PRESETS:
        for seed in range(first_seed, first_seed + seeds):
            soil = {**deposit, "preset": preset, "seed": seed}
            out[f"{preset}-seed{seed}-x"] = {"name": f"{preset}-x", "data": {**base, "soil": soil,
                                             "outputs": {"signals": soil_keep}},
                                             "variants": structures_x(), "base_dir": None}  # fmt: skip
    return out, deposit


def shear_strain(run) -> float:
    """The column's peak mean shear strain: |u_surface - u_base| / H over the run."""
    s = run.signals
    h = float(run.info.get("settled_height_m") or np.nan)
    rel = np.asarray(s["surface_displacement_x"]) - np.asarray(s["base_displacement_x"])
    return float(np.max(np.abs(rel)) / h)


def trend_rows_x(runs: dict, t_from: float | None = None) -> dict:
    """Each horizontal row's number within one seed; peaks over [t_from, end]."""
    d, b = runs["dense"], runs["bedrock"]
    disp = f"{TOP}.displacement_x"

    def pk(result, key):
        return peak(result, key, t_from)

    def ratio(run):
        sig = {"surface_acceleration": run.signals["surface_acceleration_x"],
               "bedrock_acceleration": run.signals["base_acceleration_x"]}  # fmt: skip
        view = type("R", (), {"time_s": run.time_s, "signals": sig})
        return spectral_ratio_at(view, excitation_hz(), t_from)

    col = [pk(d, f"column_ah{r:.1f}/{disp}") for r in COLUMN_RATIOS_X]

    def damaged(run):
        return pk(run, f"frame_damaged/{disp}")

    return {
        "amplification_peak_surface_over_bedrock": {
            p: pk(runs[p], "surface_acceleration_x") / pk(runs[p], "base_acceleration_x") for p in PRESETS
        },
        "amplification_fourier_at_20hz": {p: ratio(runs[p]) for p in PRESETS},
        "frame_damaged_vs_intact_surface_pct": pct(damaged(d), pk(d, f"frame_intact/{disp}")),
        "frame_damaged_vs_intact_bedrock_pct": pct(damaged(b), pk(b, f"frame_intact/{disp}")),
        "surface_vs_bedrock_signal_damaged_frame_pct": pct(damaged(d), damaged(b)),
        "dense_vs_loose_pct": pct(damaged(d), damaged(runs["loose"])),
        "column_tip_peak_displacement_vs_ah_m": dict(
            zip([f"{r:.1f}" for r in COLUMN_RATIOS_X], col, strict=True)
        ),
        "shear_strain": {p: shear_strain(runs[p]) for p in PRESETS},
        "sway_frequencies_hz": d.info.get("sway_frequencies_hz", {}),
    }  # fmt: skip


# (trend text, key, presets or None): the texts of the vertical table's rows where the question is
# the same, so the two tables stand side by side.
ROWS = (
    ("motion amplifies bedrock -> surface, peak acc. ratio, {p}",
     "amplification_peak_surface_over_bedrock", PRESETS),
    ("Fourier ratio surface/bedrock at 20 Hz, {p}", "amplification_fourier_at_20hz", PRESETS),
    ("frame damaged vs intact, peak top disp., surface signal [%]",
     "frame_damaged_vs_intact_surface_pct", None),
    ("damaged frame: surface-driven vs bedrock-driven peak disp. [%]",
     "surface_vs_bedrock_signal_damaged_frame_pct", None),
    ("dense vs loose, damaged frame peak disp. [%]", "dense_vs_loose_pct", None),
    ("peak mean shear strain of the deposit, {p}", "shear_strain", PRESETS),
)  # fmt: skip


def seeded_rows_x(per_seed: list[dict], suffix: str = "") -> list[dict]:
    """Mean and 95 % CI over seeds of each horizontal row."""
    rows = []
    for text, key, sub in ROWS:
        for part in sub or [None]:
            values = [r[key][part] if part else r[key] for r in per_seed]
            rows.append({"trend": text.format(p=part) + suffix, **mean_ci(values), "values": values})
    col = np.array([[r["column_tip_peak_displacement_vs_ah_m"][f"{a:.1f}"] for a in COLUMN_RATIOS_X]
                    for r in per_seed])  # fmt: skip
    for i in range(len(COLUMN_RATIOS_X) - 1):
        step = f"{COLUMN_RATIOS_X[i]:.1f} -> {COLUMN_RATIOS_X[i + 1]:.1f}"
        diff = col[:, i + 1] - col[:, i]
        text = f"column tip peak disp. change, a/h {step} [m] (dense){suffix}"
        rows.append({"trend": text, **mean_ci(diff),
                     "values": list(diff)})  # fmt: skip
    return rows


def _fmt(row) -> str:
    if row is None:
        return "-"
    m, lo, hi = row.get("mean"), row.get("ci_low"), row.get("ci_high")
    if m is None:
        return "-"
    if lo is None:
        return f"{m:.4g}"
    return f"{m:.4g} [{lo:.4g}, {hi:.4g}]"


def table_x(out: dict, vertical: dict | None) -> str:
    """Markdown: each horizontal row, the vertical table's same row beside it where there is one."""
    vrows = {r["trend"]: r for r in (vertical or {}).get("rows", [])}
    lines = [
        f"Shaken sideways: {out['seeds']} packing seed(s) {out['seed_list'][0]}..{out['seed_list'][-1]}, "
        f"{out['duration_s']:g} s; horizontal input {out['input']['description']}; mean [95 % CI of "
        "the mean, Student t] over the seeds (a single seed: the value alone).",
        "",
        "| trend | horizontal | vertical (reproduce --seeds) |",
        "|---|---|---|",
    ]
    for r in out["rows"]:
        lines.append(f"| {r['trend']} | {_fmt(r)} | {_fmt(vrows.get(r['trend']))} |")
    b = out["bedrock_only"]
    lines += ["", f"On bedrock (no packing sample): frame damaged vs intact, peak top sway "
              f"{b['frame_damaged_vs_intact_bedrock_pct']:+.2f} %.",
              "Sway frequencies [Hz]: " + json.dumps(
                  {k: [round(f, 3) for f in v] for k, v in out["sway_frequencies_hz"].items()})]  # fmt: skip
    if out["strain_warning"]:
        lines += ["", f"Warning: {out['strain_warning']}"]
    if vertical is None:
        lines += ["", "(no vertical table in this folder: `sandframe reproduce --seeds N --out <this "
                  "folder>` fills the last column)"]  # fmt: skip
    return "\n".join(lines) + "\n"


def reproduce_horizontal(out_dir: Path, seeds: int = 1, quick: bool = False, duration_s: float | None = None,
                         progress: bool = True, n_grains: int | None = None, first_seed: int = 1,
                         **where) -> dict:  # fmt: skip
    """The horizontal table over ``seeds`` packing seeds (finished runs kept in out_dir/runs, as
    the vertical table's), written to reproduce-horizontal.md and .json beside the vertical one."""
    from .runner import _member_runs, machine, run_kept

    if int(seeds) < 1:
        raise ConfigError(
            f"reproduce --direction horizontal: seeds = {seeds!r} is not allowed: expected >= 1"
        )
    out_dir = Path(out_dir)
    duration = duration_s or example_duration_s(quick)
    todo_jobs, deposit = jobs(int(seeds), quick, duration, n_grains, int(first_seed))
    seed_list = list(range(int(first_seed), int(first_seed) + int(seeds)))
    results, code = run_kept(todo_jobs, out_dir, progress, "reproduce (horizontal)", **where)
    per_seed = []
    for seed in seed_list:
        runs = {"bedrock": _member_runs(results, "bedrock")}
        runs.update({p: _member_runs(results, f"{p}-seed{seed}-x") for p in PRESETS})
        per_seed.append(trend_rows_x(runs))
    strains = [r["shear_strain"][p] for r in per_seed for p in PRESETS]
    worst = max(strains)
    out = {
        "direction": "horizontal",
        "seeds": int(seeds),
        "seed_list": seed_list,
        "code_version": code,
        "machine": machine(),
        "quick": quick,
        "duration_s": duration,
        "deposit": deposit,
        "input": {**bedrock_x(), "peak_acceleration_g": PEAK_ACCELERATION_G,
                  "description": f"{PEAK_ACCELERATION_G:g} g at {excitation_hz():g} Hz, cosine ramp over "
                                 f"{RAMP_CYCLES} cycles"},  # fmt: skip
        "confidence": f"{T_INTERVAL}, over the seeds",
        "rows": seeded_rows_x(per_seed),
        "bedrock_only": {k: per_seed[0][k] for k in ("frame_damaged_vs_intact_bedrock_pct",)},
        "sway_frequencies_hz": per_seed[0]["sway_frequencies_hz"],
        "max_shear_strain": worst,
        "strain_warning": (f"a run reached a mean shear strain of {worst:.3g} > {STRAIN_WARN:g}: past the "
                           "DEM sand's small-strain range (G/G_max below about 0.6)")
                          if worst > STRAIN_WARN else "",
    }  # fmt: skip
    if out["strain_warning"]:
        warn(f"reproduce (horizontal): {out['strain_warning']}")
    vertical = None
    vfile = out_dir / "reproduce-seeds.json"
    if vfile.is_file():
        try:
            vertical = json.loads(vfile.read_text())
        except ValueError:
            warn(f"reproduce (horizontal): {str(vfile)!r} cannot be read: the vertical column stays empty")
    from .tables import plain

    text = json.dumps(out, indent=2, default=plain)
    atomic_write(out_dir / "reproduce-horizontal.json", lambda tmp: tmp.write_text(text))
    md = table_x(out, vertical)
    atomic_write(out_dir / "reproduce-horizontal.md", lambda tmp: tmp.write_text(md))
    out["markdown"] = md
    return out
