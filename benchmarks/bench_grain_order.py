"""What the grains' order in memory is worth: the settled deposit stepped in three numberings.

    python benchmarks/bench_grain_order.py [--tiles 1] [--steps 300] [--repeats 5]

- ``as built``: the order the deposit generator lays grains down in (row by row from the base;
  settling moves a grain about a radius, so neighbours stay a row apart in memory),
- ``shuffled``: a random permutation (what a reorder would repair),
- ``cell order``: sorted by a cell of one diameter, rows of cells from the base (what a
  reorder at list rebuilds would keep),
- with ``--tiles K``, ``as built`` is the tiles numbered one after the other (a neighbour across
  a tile's edge is a tile away in memory); ``sandframe bench`` numbers its tiled deposits in
  cell order, as the generator numbers a deposit that wide.

Each is a copy of the same grains (the same physics: tests/unit/test_grain_order.py), stepped
from the same state with the same shaking, alternated, best of ``repeats``; the report gives
grain-steps per second and how far apart neighbours are in memory (median |i - j| of the list).
``--tiles K`` tiles the 4000-grain deposit K times across the width (``sandframe bench``'s 16 000
and 64 000 grains).
"""

import argparse
import time

import numpy as np

from soil_fmu import kernels as K
from soil_fmu.config import SoilConfig
from soil_fmu.model import SoilModel
from soil_fmu.system import GrainSystem


def copy_in_order(s: GrainSystem, perm: np.ndarray) -> GrainSystem:
    c = GrainSystem(s.pos[perm], s.radius[perm], s.mass[perm], s.inertia[perm], s.mat[perm], s.tables(),
                    s.width, s.gravity, s.skin, s.tangential, s.rolling)  # fmt: skip
    c.set_threads(1)
    c.chooser = None
    return c


def list_spread(s: GrainSystem) -> float:
    start, js = s.pairs()[:2]
    i = np.repeat(np.arange(s.n), np.diff(start[: s.n + 1]))
    return float(np.median(np.abs(js[: start[s.n]] - i)))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--tiles", type=int, default=1)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    model = SoilModel(SoilConfig.from_parameters({"n_grains": 4000, "threads": 1}))
    base = model.system
    if args.tiles > 1:  # tile after tile (sandframe bench renumbers them: cell order here)
        from master.studies.bench import _system_from

        base = _system_from(model, args.tiles, threads=1, rows=False)
    n = base.n
    d = 2.0 * float(base.radius.max())
    cx = np.floor((base.pos[:, 0] % base.width) / d)
    cy = np.floor((base.pos[:, 1] - base.pos[:, 1].min()) / d)
    orders = {
        "as built": np.arange(n),
        "shuffled": np.random.default_rng(1).permutation(n),
        "cell order": np.lexsort((base.pos[:, 0], cx, cy)),
    }
    systems = {name: copy_in_order(base, p) for name, p in orders.items()}
    dt, w = model.dt_s, 2 * np.pi * 20.0
    states = {}
    for name, s in systems.items():
        s.run(20, 0.0, dt, K.MOTION_HARMONIC_DISPLACEMENT, 4e-4, w)  # compile, and a live contact history
        states[name] = s.new_state()
        s.save_state(states[name])
    best = dict.fromkeys(systems, np.inf)
    for r in range(args.repeats):
        names = list(systems)[:: -1 if r % 2 else 1]
        for name in names:
            s = systems[name]
            s.restore_state(states[name])
            t0 = time.perf_counter()
            s.run(args.steps, 20 * dt, dt, K.MOTION_HARMONIC_DISPLACEMENT, 4e-4, w, check_energy=False)
            best[name] = min(best[name], time.perf_counter() - t0)
    ref = best["as built"]
    print(f"{n} grains, {args.steps} steps, best of {args.repeats} (alternated), one thread")
    for name, wall in best.items():
        rate = args.steps * n / wall
        spread = list_spread(systems[name])
        print(f"{name:12s} {rate:10.3e} grain-steps/s  {1e9 / rate:6.1f} ns  speed vs as built "
              f"{ref / wall:5.3f}  median |i - j| {spread:8.0f}")  # fmt: skip


if __name__ == "__main__":
    main()
