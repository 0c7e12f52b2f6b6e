"""A real finer deposit against the bench's tiled one: the same grain count, stepped alternated.

    python benchmarks/bench_real_deposit.py [--grains 16000] [--seed 1] [--repeats 5]

``sandframe bench`` measures 16 000 and 64 000 grains on the settled 4000-grain deposit tiled
across the width. This settles (once; then cached) the paper's 1 m x 1.9 m column in ``--grains``
grains of the same sand (k x r / R, R the 4000-grain mean radius: the grain_refinement study's
consistent row) and steps it, the tiled deposit of the same count and the 4000-grain deposit,
one thread, alternated, best of ``repeats``; it prints ns per grain-step with the listed pairs,
contacts, rebuilds and how far apart neighbours are in memory. The first run settles 16 000
grains: about 8 min on one core here.
"""

import argparse
import math
import time

import numpy as np
from bench_grain_order import list_spread  # this folder: the same measure of the order

from master.studies.bench import _system_from
from soil_fmu import kernels as K
from soil_fmu.config import SoilConfig, grain_mean_radius_m
from soil_fmu.model import SoilModel


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--grains", type=int, default=16000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    if args.grains % 4000:
        raise SystemExit(f"--grains = {args.grains} is not allowed: expected a multiple of 4000 (the tiles)")
    base = {"n_layers": 4, "deposit_height_m": 1.9, "width_m": 1.0, "preset": "dense", "seed": args.seed,
            "threads": 1}  # fmt: skip
    m4 = SoilModel(SoilConfig.from_parameters({**base, "n_grains": 4000}))
    t0 = time.perf_counter()
    r_ref = grain_mean_radius_m(4000, 1.9, 1.0)
    fine = SoilModel(SoilConfig.from_parameters({**base, "n_grains": args.grains,
                                                 "stiffness_reference_radius_m": r_ref}))  # fmt: skip
    print(f"{args.grains}-grain deposit: {'from the cache' if fine.from_cache else 'settled'} in "
          f"{time.perf_counter() - t0:.0f} s")  # fmt: skip
    systems = {
        "4000 real": (m4.system, m4.dt_s),
        f"{args.grains} real": (fine.system, fine.dt_s),
        f"{args.grains} tiled": (_system_from(m4, args.grains // 4000, 1), m4.dt_s),
    }
    w = 2 * math.pi * 20.0
    states = {}
    for name, (s, dt) in systems.items():
        s.set_threads(1)
        s.chooser = None
        s.run(20, 0.0, dt, K.MOTION_HARMONIC_DISPLACEMENT, 4e-4, w)
        states[name] = s.new_state()
        s.save_state(states[name])
    best = dict.fromkeys(systems, np.inf)
    rebuilds = {}
    for r in range(args.repeats):
        for name in list(systems)[:: -1 if r % 2 else 1]:
            s, dt = systems[name]
            s.restore_state(states[name])
            t = time.perf_counter()
            st = s.run(300, 20 * dt, dt, K.MOTION_HARMONIC_DISPLACEMENT, 4e-4, w, check_energy=False)
            best[name] = min(best[name], time.perf_counter() - t)
            rebuilds[name] = int(st[K.STAT_REBUILDS])
    for name, (s, _dt) in systems.items():
        start = s.pairs()[0]
        print(f"{name:12s} {best[name] * 1e9 / (300 * s.n):5.1f} ns per grain-step  pairs/grain "
              f"{start[s.n] / s.n:.2f}  contacts/grain {s.stats[K.STAT_CONTACTS] / s.n:.2f}  rebuilds "
              f"{rebuilds[name]}  median |i - j| {list_spread(s):.0f}")  # fmt: skip


if __name__ == "__main__":
    main()
