"""A/B of the DEM step kernel against an earlier revision's, in one process, alternated.

    python benchmarks/bench_kernel_ab.py [REV] [--grains 4000] [--steps 300] [--repeats 5] [--tiles 1]

REV (default HEAD: the committed kernel against the working tree's) is read with `git show`
into a temporary module with its own numba cache; both kernels advance copies of the same
settled deposit from the same state, one after the other, ``repeats`` times; the best time of
each is reported in grain-steps per second, and the two end states are compared. ``--tiles K``
runs the settled deposit tiled K times across the periodic width (as ``sandframe bench`` builds
its 16 000 and 64 000 grain deposits: the same packing, no long settling). A revision
whose run_steps takes the tuple bundles (c50e2f9 and later) is called with the same bundles;
db12a9a (42 positional arguments) is called the old way.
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
    ap.add_argument("rev", nargs="?", default="HEAD")
    ap.add_argument("--grains", type=int, default=4000)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--tiles", type=int, default=1, help="the deposit tiled this many times in x")
    ap.add_argument("--threads", type=int, default=1, help="force-pass threads (2: the threaded pass)")
    args = ap.parse_args()
    from soil_fmu import kernels as K
    from soil_fmu.config import SoilConfig
    from soil_fmu.model import SoilModel

    old = old_kernels(args.rev)
    model = SoilModel(SoilConfig.from_parameters({"n_grains": args.grains, "threads": 1}))
    if args.tiles > 1:
        from master.studies.bench import _system_from

        model.system = _system_from(model, args.tiles, threads=1)
    s = model.system
    s.set_threads(args.threads)
    s.chooser = None  # no automatic switching inside an A/B
    dt, w = model.dt_s, 2 * np.pi * 20.0
    start = s.new_state()
    s.run(20, 0.0, dt, K.MOTION_HARMONIC_DISPLACEMENT, 4e-4, w)  # JIT out of the timing
    s.save_state(start)
    t_start = 20 * dt

    def run_new():
        s.run(args.steps, t_start, dt, K.MOTION_HARMONIC_DISPLACEMENT, 4e-4, w, check_energy=False)

    bundled = old.run_steps.py_func.__code__.co_argcount == 13
    old_scratch = s._scratch
    if not hasattr(old, "PACK_COLUMNS"):  # before the packed rows: (fbuf, tbuf, cstats, fstats, threaded)
        chunks = s._acc.shape[0]
        rows = s.n if chunks > 1 else 1
        old_scratch = (np.zeros((chunks, rows, 2)), np.zeros((chunks, rows)), np.zeros_like(s._cstats),
                       np.zeros(K.N_FORCE_STATS), s._threaded)  # fmt: skip

    old_cn = None
    if hasattr(old, "pair_damping"):  # before the pair coefficient rows: one dashpot per pair
        old_cn = (np.zeros(s.capacity), np.zeros(s.capacity))

    def old_lists():
        if old_cn is None:
            return s.lists()
        c = int(s.current[0])
        old.pair_damping(s.nb_start[c], s.nb_j[c], s.mass, s.mat, s.kn, s.beta, old_cn[c])
        return (s.nb_start, s.nb_j, s.nb_hist, old_cn, s.current, s.ref_pos)

    def run_old():
        lists = old_lists()
        if bundled:
            bundles = (
                (s.grains(), s.tables(), lists, s.wall())
                if hasattr(s, "wall")
                else (s._grains, s._tables(), s._lists(), (s.wall_hist, s.wall_cn))
            )  # a system before c50e2f9
            old.run_steps(
                args.steps, t_start, dt, *bundles,
                (K.MOTION_HARMONIC_DISPLACEMENT, 4e-4, w, 0.0), s.base,
                (s.gravity, s.width, s.skin, s.capacity, s.tangential, s.rolling, 0.0, 0.5),
                s.stats, s.status, old_scratch,
            )  # fmt: skip
            return
        old.run_steps(
            args.steps, t_start, dt, s.pos, s.vel, s.omega, s.force, s.torque, s.radius, s.mass,
            s.inertia, s.mat, s.kn, s.ks, s.beta, s.mu, s.mur, s.gravity, s.width,
            K.MOTION_HARMONIC_DISPLACEMENT, 4e-4, w, s.base, s.nb_start, s.nb_j, s.nb_hist, old_cn,
            s.current, s.wall_hist, s.wall_cn, s.ref_pos, s.skin, s.capacity, s.tangential, s.rolling, 0.0,
            0.5, s.stats, s.status, s._fbuf, s._tbuf, s._cstats,
        )  # fmt: skip

    before, after = f"before ({args.rev})", "after (working tree)"
    best = {before: np.inf, after: np.inf}
    ends = {}
    for r in range(args.repeats):
        pairs = ((before, run_old), (after, run_new))
        for name, fn in pairs[::-1] if r % 2 else pairs:  # ABBA: neither always runs first
            s.restore_state(start)
            t0 = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t0)
            ends[name] = s.pos.copy()
    a, b = ends.values()
    for name, wall in best.items():
        rate, per_step = args.steps * s.n / wall, wall * 1e6 / args.steps
        print(f"{name:28s} {rate:10.3e} grain-steps/s  ({per_step:.1f} us/step)")
    ratio = best[before] / best[after]
    print(f"after / before speed: {ratio:.3f}; end states differ by {np.abs(a - b).max():.3g} m")


if __name__ == "__main__":
    sys.exit(main())
