"""A/B of the whole DEM step, an earlier revision's tree against this one, each in its own process.

    python benchmarks/ab_trees.py REV [--grains 4000] [--tiles 1] [--steps 600] [--threads 1] [--rounds 5]

bench_kernel_ab.py runs two kernels on one GrainSystem, so a change of the system's arrays
(layout, dtypes) reaches both; this checks REV out into a temporary git worktree and times
``GrainSystem.run`` there and in the working tree, alternately (round after round, so a drift
of the machine's speed reaches both), each run a fresh process on the settled deposit (tiled
``--tiles`` times across the width, as ``sandframe bench`` builds its large deposits), best of
3 calls per process; the best of each side and their ratio are printed. Each tree settles its
own deposit once (the deposit key holds the settling code's hash) in a temporary cache.
"""

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

MEASURE = """
import sys, time
import numpy as np
tree, grains, tiles, steps, threads = sys.argv[1], *map(int, sys.argv[2:6])
sys.path.insert(0, tree)
from soil_fmu import kernels as K
from soil_fmu.config import SoilConfig
from soil_fmu.model import SoilModel
model = SoilModel(SoilConfig.from_parameters({"n_grains": grains, "threads": 1}))
s = model.system
if tiles > 1:
    from master.studies.bench import _system_from
    s = _system_from(model, tiles, threads=1)
s.set_threads(threads)
s.chooser = None
dt, w = model.dt_s, 2 * np.pi * 20.0
s.run(20, 0.0, dt, K.MOTION_HARMONIC_DISPLACEMENT, 4e-4, w)
best = 1e300
for _ in range(3):
    t0 = time.perf_counter()
    s.run(steps, 0.0, dt, K.MOTION_HARMONIC_DISPLACEMENT, 4e-4, w, check_energy=False)
    best = min(best, time.perf_counter() - t0)
print(s.n * steps / best)
"""


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("rev")
    ap.add_argument("--grains", type=int, default=4000)
    ap.add_argument("--tiles", type=int, default=1)
    ap.add_argument("--steps", type=int, default=600)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="sandframe-ab-trees-"))
    old = tmp / "tree"
    subprocess.run(["git", "worktree", "add", "--detach", "-q", str(old), args.rev], cwd=ROOT, check=True)
    env = {**os.environ, "SANDFRAME_CACHE": str(tmp / "cache")}
    trees = {f"before ({args.rev})": old, "after (working tree)": ROOT}
    best = dict.fromkeys(trees, 0.0)
    try:
        for r in range(args.rounds):
            for name, tree in trees.items():
                cmd = [sys.executable, "-c", MEASURE, str(tree), str(args.grains), str(args.tiles),
                       str(args.steps), str(args.threads)]  # fmt: skip
                out = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True, check=True)
                rate = float(out.stdout.split()[-1])
                best[name] = max(best[name], rate)
                print(f"round {r + 1}: {name:28s} {rate:10.3e} grain-steps/s", flush=True)
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(old)], cwd=ROOT, check=False)
    for name, rate in best.items():
        print(f"{name:28s} best {rate:10.3e} grain-steps/s ({1e9 / rate:.1f} ns per grain-step)")
    a, b = best.values()
    print(f"after / before speed: {b / a:.3f}")


if __name__ == "__main__":
    sys.exit(main())
