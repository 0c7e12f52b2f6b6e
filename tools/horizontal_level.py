"""The evidence for the horizontal reproduce table's input level: each preset's peak mean shear
strain against the peak base acceleration of the paper's 20 Hz motion shaken sideways.

    python tools/horizontal_level.py [--levels 0.01 0.02 0.03 0.04 0.05] [--seeds 1 2] [--out DIR]

Each (level, preset, seed) is one 3 s run of the paper's deposit (4000 grains) with the
horizontal displacement of master.studies.reproduce.horizontal (20 Hz, 2-cycle ramp) at that
peak acceleration; the strain is |u_surface - u_base| / H, its peak over the run. Two runs at a
time (one per core). Writes level.md and level.json.
"""

import argparse
import json
import math
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

PRESETS = ("dense", "medium", "loose")


def one(args) -> dict:
    level_g, preset, seed = args
    import tempfile

    import numpy as np

    import sandframe
    from master.studies.reproduce.horizontal import RAMP_CYCLES
    from master.studies.reproduce.scenario import excitation_hz, paper_soil

    f = excitation_hz()
    amp = level_g * 9.80665 / (2 * math.pi * f) ** 2
    scene = {
        "run": {"duration_s": 3.0, "step_s": 1e-3},
        "bedrock_x": {
            "kind": "displacement",
            "amplitude": amp,
            "frequency_hz": f,
            "ramp_cycles": RAMP_CYCLES,
        },
        "soil": {**paper_soil(False), "preset": preset, "seed": seed},
        "outputs": {"signals": ["surface_displacement_x", "base_displacement_x"]},
    }
    with tempfile.TemporaryDirectory() as tmp:
        r = sandframe.run(scene, out=tmp, progress=False)
    rel = np.abs(r.signals["surface_displacement_x"] - r.signals["base_displacement_x"])
    return {"level_g": level_g, "preset": preset, "seed": seed,
            "strain": float(rel.max() / r.summary["settled_height_m"])}  # fmt: skip


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", type=float, nargs="+", default=[0.01, 0.02, 0.03, 0.04, 0.05])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--out", default="runs/horizontal-level")
    args = ap.parse_args(argv)
    jobs = [(g, p, s) for g in args.levels for p in PRESETS for s in args.seeds]
    with ProcessPoolExecutor(max_workers=min(2, os.cpu_count() or 1)) as pool:
        rows = list(pool.map(one, jobs))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "level.json").write_text(json.dumps(rows, indent=2))
    lines = ["| peak base acc. [g] | " + " | ".join(f"{p}: strain (seeds {', '.join(map(str, args.seeds))})"
                                             for p in PRESETS) + " |",
             "|---" * (1 + len(PRESETS)) + "|"]  # fmt: skip
    for g in args.levels:
        cells = []
        for p in PRESETS:
            vals = [r["strain"] for r in rows if r["level_g"] == g and r["preset"] == p]
            cells.append(", ".join(f"{v:.2g}" for v in vals))
        lines.append(f"| {g:g} | " + " | ".join(cells) + " |")
    text = "\n".join(lines) + "\n"
    (out / "level.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
