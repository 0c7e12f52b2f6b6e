"""The presets' measured density over packing seeds: what 'dense', 'medium' and 'loose' are.

python tools/preset_density.py [--seeds 8] [--quick] [--workers 2] [--presets dense,medium]

Settles (or loads from the deposit cache) each preset's deposit for seeds 1..N - the paper's
4000 grains, or the quick 400 - measures it (soil_fmu.measure) and writes the mean +- 95 % CI
over the seeds of the bulk packing fraction, void ratio, coordination, rattler fraction and K0
to docs/deposit/preset_density.md (and .json), with each settling's simulated time and wall
time (a fresh $SANDFRAME_CACHE settles every deposit: what a new seed costs; one worker lets
settling use both cores).
"""

import argparse
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

KEYS = ("packing_fraction", "void_ratio", "coordination_number", "mechanical_coordination_number",
        "rattler_fraction", "k0", "settled_height_m")  # fmt: skip


def measure(args):
    preset, seed, quick = args
    from master.studies.reproduce import paper_soil
    from soil_fmu.config import SoilConfig
    from soil_fmu.model import SoilModel

    t0 = time.perf_counter()
    model = SoilModel(SoilConfig.from_parameters({**paper_soil(quick), "preset": preset, "seed": seed}))
    state = model.deposit_state
    values = {k: state.get(k) for k in KEYS}
    values["settle_time_s"] = model.settle_time_s
    return preset, seed, values, time.perf_counter() - t0, model.from_cache


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=8)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--presets", default=None, help="comma-separated (default: all)")
    parser.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "docs" / "deposit"))
    args = parser.parse_args()
    from master.analysis.stats import mean_ci
    from master.studies.reproduce import PRESETS, paper_soil

    presets = PRESETS if args.presets is None else tuple(args.presets.split(","))
    jobs = [(p, s, args.quick) for p in presets for s in range(1, args.seeds + 1)]
    rows = {p: [] for p in presets}
    walls = {p: [] for p in presets}
    with ProcessPoolExecutor(args.workers) as pool:
        for preset, seed, values, wall, cached in pool.map(measure, jobs):
            rows[preset].append(values)
            walls[preset].append(None if cached else wall)
            print(f"{preset} seed {seed}: packing fraction {values['packing_fraction']:.4f} "
                  f"({'cached' if cached else 'settled'} in {wall:.0f} s)", flush=True)  # fmt: skip
    out = {"deposit": paper_soil(args.quick), "seeds": args.seeds, "presets": {}}
    lines = [
        f"Presets measured over {args.seeds} packing seeds ({out['deposit']['n_grains']} grains, "
        f"{out['deposit']['deposit_height_m']} m, `python tools/preset_density.py`): mean +- 95 % CI.",
        "",
        "| preset | packing fraction | void ratio | coordination | mechanical coord. | rattlers | K0 "
        "| settled height [m] | simulated [s] | wall, settled here [s] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for p in presets:
        stats = {k: mean_ci([r[k] for r in rows[p]]) for k in (*KEYS, "settle_time_s")}
        stats["wall_s"] = mean_ci([w for w in walls[p] if w is not None])
        keys = (*KEYS, "settle_time_s")
        out["presets"][p] = {k: {**stats[k], "values": [r[k] for r in rows[p]]} for k in keys}
        out["presets"][p]["wall_s"] = {**stats["wall_s"], "values": walls[p]}

        def cell(k, fmt=".4f", stats=stats):
            s = stats[k]
            if s["mean"] is None:
                return "n/a"
            if s["half_width"] is None:  # one value (e.g. one seed settled here, the rest cached)
                return f"{s['mean']:{fmt}} (n={s['n']})"
            return f"{s['mean']:{fmt}} +- {s['half_width']:{fmt}}"

        lines.append(f"| {p} | {cell('packing_fraction')} | {cell('void_ratio')} "
                     f"| {cell('coordination_number', '.3f')} "
                     f"| {cell('mechanical_coordination_number', '.3f')} | {cell('rattler_fraction', '.4f')} "
                     f"| {cell('k0', '.3f')} | {cell('settled_height_m', '.4f')} "
                     f"| {cell('settle_time_s', '.2f')} | {cell('wall_s', '.0f')} |")  # fmt: skip
    dest = Path(args.out)
    dest.mkdir(parents=True, exist_ok=True)
    stem = "preset_density" if args.presets is None else "preset_density-" + "-".join(presets)
    (dest / f"{stem}.json").write_text(json.dumps(out, indent=2))
    (dest / f"{stem}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    sys.stdout.flush()


if __name__ == "__main__":
    main()
