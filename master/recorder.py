"""A run's folder: results.csv (units in the header), summary.json, plots."""

import json
from datetime import datetime
from pathlib import Path

import numpy as np

from .scene import unit_of


def new_run_dir(root: Path, name: str) -> Path:
    """A fresh folder runs/<scene>-<timestamp>[-n]: a second run never overwrites a first."""
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    base = Path(root) / f"{name}-{stamp}"
    path, k = base, 1
    while path.exists():
        k += 1
        path = base.with_name(f"{base.name}-{k}")
    path.mkdir(parents=True)
    return path


def summary(result) -> dict:
    peaks = {s: float(np.max(np.abs(v))) if v.size else 0.0 for s, v in result.signals.items()}
    rms = {s: float(np.sqrt(np.mean(v**2))) if v.size else 0.0 for s, v in result.signals.items()}
    out = {
        "scene": result.plan.name,
        "complete": result.complete,
        "message": result.message,
        "duration_s": float(result.time_s[-1]) if result.time_s.size else 0.0,
        "step_s": result.plan.step_s,
        "order": result.plan.order,
        "wall_s": result.wall_s,
        "fmus": result.instantiated,
        "peak": peaks,
        "rms": rms,
        **result.info,
    }
    if "surface_acceleration" in peaks and peaks.get("bedrock_acceleration"):
        out["amplification_peak_surface_over_bedrock"] = (
            peaks["surface_acceleration"] / peaks["bedrock_acceleration"]
        )
    return out


def write_run(result, out_dir: Path, plots: bool = True) -> Path:
    out_dir = Path(out_dir)
    names = list(result.signals)
    header = ",".join(["time [s]"] + [f"{s} [{unit_of(s)}]" for s in names])
    table = np.column_stack([result.time_s] + [result.signals[s] for s in names])
    np.savetxt(out_dir / "results.csv", table, delimiter=",", header=header, comments="", fmt="%.10g")
    (out_dir / "summary.json").write_text(json.dumps(summary(result), indent=2))
    if plots and result.time_s.size > 1:
        from .plots import plot_run

        plot_run(result, out_dir)
    return out_dir
