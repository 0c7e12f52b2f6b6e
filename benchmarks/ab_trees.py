"""A/B of the whole DEM step, an earlier revision's tree against this one, each in its own process.

    python benchmarks/ab_trees.py REV [--grains 4000] [--tiles 1] [--rows] [--steps 600] [--threads 1]
                                      [--rounds 5]

bench_kernel_ab.py runs two kernels on one GrainSystem, so a change of the system's arrays
(layout, dtypes) reaches both; this checks REV out into a temporary git worktree and times
``GrainSystem.run`` there and in the working tree, alternately (round after round, so a drift
of the machine's speed reaches both), each run a fresh process on the same settled grains (this
tree's deposit, exported once; tiled ``--tiles`` times across the width, as ``sandframe bench``
builds its large deposits; numbered tile after tile, or with ``--rows`` row by row across the
whole width as `sandframe bench` numbers them), best of 3 calls per process; the best of each
side and their ratio are printed. (Each tree settling its own deposit compared two packings,
not two kernels.)
"""

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

EXPORT = """
import sys
import numpy as np
sys.path.insert(0, sys.argv[1])
from soil_fmu.config import SoilConfig
from soil_fmu.model import SoilModel
model = SoilModel(SoilConfig.from_parameters({"n_grains": int(sys.argv[3]), "threads": 1}))
s = model.system
np.savez(sys.argv[2], pos=s.pos, radius=s.radius, mass=s.mass, inertia=s.inertia, mat=s.mat,
         dt=model.dt_s, skin=s.skin, tangential=s.tangential, rolling=s.rolling)
"""

MEASURE = """
import sys, time
import numpy as np
tree, deposit, grains, tiles, steps, threads, rows = sys.argv[1], sys.argv[2], *map(int, sys.argv[3:8])
sys.path.insert(0, tree)
from soil_fmu import kernels as K
from soil_fmu.config import SoilConfig
from soil_fmu.system import GrainSystem, pair_tables
cfg = SoilConfig.from_parameters({"n_grains": grains, "threads": 1})
d = np.load(deposit)
w0 = cfg.deposit.width_m
pos = np.concatenate([d["pos"] + np.array([k * w0, 0.0]) for k in range(tiles)])
row = np.floor((pos[:, 1] - pos[:, 1].min()) / (2.0 * float(d["radius"].max())))
order = np.lexsort((pos[:, 0], row)) if rows and tiles > 1 else np.arange(len(pos))
pos = pos[order]
rep = lambda a: np.concatenate([a] * tiles)[order]
s = GrainSystem(pos, rep(d["radius"]), rep(d["mass"]), rep(d["inertia"]), rep(d["mat"]),
                pair_tables(cfg.deposit.layers), w0 * tiles, cfg.deposit.gravity_m_s2, float(d["skin"]),
                tangential=bool(d["tangential"]), rolling=bool(d["rolling"]))
s.set_threads(threads)
s.chooser = None
dt, w = float(d["dt"]), 2 * np.pi * 20.0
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
    ap.add_argument("--rows", action="store_true", help="number the tiled grains row by row (as the bench)")
    ap.add_argument("--steps", type=int, default=600)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="sandframe-ab-trees-"))
    old = tmp / "tree"
    subprocess.run(["git", "worktree", "add", "--detach", "-q", str(old), args.rev], cwd=ROOT, check=True)
    env = {**os.environ, "SANDFRAME_CACHE": str(tmp / "cache")}
    trees = {f"before ({args.rev})": old, "after (working tree)": ROOT}
    deposit = tmp / "deposit.npz"  # both trees run the same settled grains (this tree settles them)
    export = [sys.executable, "-c", EXPORT, str(ROOT), str(deposit), str(args.grains)]
    subprocess.run(export, cwd=tmp, env=env, check=True, capture_output=True)
    best = dict.fromkeys(trees, 0.0)
    try:
        for r in range(args.rounds):
            for name, tree in trees.items():
                cmd = [sys.executable, "-c", MEASURE, str(tree), str(deposit)]
                cmd += [str(a) for a in (args.grains, args.tiles, args.steps, args.threads, int(args.rows))]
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
