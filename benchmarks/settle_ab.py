"""Settling the paper's dense deposit from nothing, with the FIRE tail and without, alternated.

    python benchmarks/settle_ab.py [--seeds 1,3] [--repeats 2] [--threads 1]

Each settling is a fresh process (``soil_fmu.packing.settle``, no cache): "without" sets
FIRE_FROM_KE below zero, so the packing settles by damped dynamics to the end, as PACKING_VERSION 5
did. Prints the wall time, the simulated (for FIRE: fictitious) time and the release rounds of each,
then the best of each side per seed and their ratio.
"""

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

ONE = """
import json, sys, time
sys.path.insert(0, sys.argv[1])
from soil_fmu import packing
from soil_fmu.config import SoilConfig
from master.studies.reproduce import paper_soil
fire, seed, threads = sys.argv[2] == "fire", int(sys.argv[3]), int(sys.argv[4])
if not fire:
    packing.FIRE_FROM_KE = -1.0
cfg = SoilConfig.from_parameters({**paper_soil(False), "preset": "dense", "seed": seed})
t0 = time.perf_counter()
s = packing.settle(cfg.deposit, threads=threads)
print(json.dumps({"wall_s": time.perf_counter() - t0, "simulated_s": s.settle_time_s,
                  "fire_s": s.settle_fire_time_s, "releases": s.settle_releases}))
"""


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", default="1,3")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    env = {**os.environ, "OMP_NUM_THREADS": str(max(1, args.threads))}
    best = {}
    for seed in map(int, args.seeds.split(",")):
        for r in range(args.repeats):
            for mode in ("dynamics", "fire") if r % 2 == 0 else ("fire", "dynamics"):
                cmd = [sys.executable, "-c", ONE, str(ROOT), mode, str(seed), str(args.threads)]
                out = json.loads(
                    subprocess.run(cmd, env=env, capture_output=True, text=True, check=True).stdout
                )
                best[seed, mode] = min(best.get((seed, mode), 1e300), out["wall_s"])
                what = f"{out['simulated_s']:.2f} s simulated ({out['fire_s']:.2f} s of it FIRE)"
                print(
                    f"seed {seed} {mode:8s}: {out['wall_s']:6.1f} s wall, {what}, {out['releases']} releases"
                )
        print(f"seed {seed}: best {best[seed, 'dynamics']:.1f} s -> {best[seed, 'fire']:.1f} s "
              f"({best[seed, 'dynamics'] / best[seed, 'fire']:.2f}x)")  # fmt: skip


if __name__ == "__main__":
    sys.exit(main())
