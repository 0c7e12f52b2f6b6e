"""A/B of the DEM step kernel against an earlier revision's, in one process, alternated.

    python benchmarks/bench_kernel_ab.py [REV] [--grains 4000] [--steps 300] [--repeats 5]

REV (default db12a9a, before run_steps was split into named helpers) is read with `git show`
into a temporary module with its own numba cache; both kernels advance copies of the same
settled deposit from the same state, one after the other, ``repeats`` times; the best time of
each is reported in grain-steps per second, and the two end states are compared.
"""

import argparse
import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def old_kernels(rev: str):
    src = subprocess.run(["git", "show", f"{rev}:soil_fmu/kernels.py"], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout  # fmt: skip
    path = Path(tempfile.mkdtemp(prefix="sandframe-ab-")) / "kernels_old.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location("kernels_old", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("rev", nargs="?", default="db12a9a")
    ap.add_argument("--grains", type=int, default=4000)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    from soil_fmu import kernels as K
    from soil_fmu.config import SoilConfig
    from soil_fmu.model import SoilModel

    old = old_kernels(args.rev)
    model = SoilModel(SoilConfig.from_parameters({"n_grains": args.grains, "threads": 1}))
    s = model.system
    start = s.new_state()
    model.advance(0.0, 20 * model.dt_s)  # JIT out of the timing
    s.save_state(start)
    dt, w = model.dt_s, 2 * np.pi * 20.0

    def run_new():
        s.run(args.steps, model.time_s, dt, K.MOTION_HARMONIC_DISPLACEMENT, 4e-4, w, check_energy=False)

    def run_old():
        old.run_steps(
            args.steps, model.time_s, dt, s.pos, s.vel, s.omega, s.force, s.torque, s.radius, s.mass,
            s.inertia, s.mat, s.kn, s.ks, s.beta, s.mu, s.mur, s.gravity, s.width,
            K.MOTION_HARMONIC_DISPLACEMENT, 4e-4, w, s.base, s.nb_start, s.nb_j, s.nb_hist, s.nb_cn,
            s.current, s.wall_hist, s.wall_cn, s.ref_pos, s.skin, s.capacity, s.tangential, s.rolling, 0.0,
            0.5, s.stats, s.status, s._fbuf, s._tbuf, s._cstats,
        )  # fmt: skip

    best = {"before (42 arguments)": np.inf, "after (named helpers)": np.inf}
    ends = {}
    for _ in range(args.repeats):
        for name, fn in (("before (42 arguments)", run_old), ("after (named helpers)", run_new)):
            s.restore_state(start)
            t0 = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t0)
            ends[name] = s.pos.copy()
    a, b = ends.values()
    for name, wall in best.items():
        rate, per_step = args.steps * s.n / wall, wall * 1e6 / args.steps
        print(f"{name:24s} {rate:10.3e} grain-steps/s  ({per_step:.1f} us/step)")
    ratio = best["before (42 arguments)"] / best["after (named helpers)"]
    print(f"after / before speed: {ratio:.3f}; end states differ by {np.abs(a - b).max():.3g} m")


if __name__ == "__main__":
    sys.exit(main())
