"""What one thread's kernel call costs by what it does: a grain's row, a listed pair, a pair in
touch, a list rebuild (soil_fmu.threads.WORK_*, which the automatic threads weigh a call's time
against).

    python benchmarks/bench_pass_costs.py [--grains 4000] [--steps 300] [--repeats 7]

The resting deposit of the default sand (one thread, the plain pass, gravity off where nothing
may move) stepped as it is, spread three times apart (no pairs: the rows alone) and spread by
about a third of the skin (the pairs listed, none in touch); the differences give the costs.
Best of ``repeats``, each case twice. The rebuild: GrainSystem.rebuild, best of 20.
"""

import argparse
import time

import numpy as np

from soil_fmu import kernels as K
from soil_fmu.config import SoilConfig
from soil_fmu.model import SoilModel


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--grains", type=int, default=4000)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    model = SoilModel(SoilConfig.from_parameters({"n_grains": args.grains, "threads": 1}))
    s = model.system
    s.chooser = None
    s.set_threads(1, chunks=1)
    pos0, width0 = s.pos.copy(), s.width

    def setup(scale):
        s.width = width0 * scale  # the periodic images keep their distance
        s.pos[:] = pos0 * scale
        s.vel[:] = 0.0
        s.omega[:] = 0.0
        s.rebuild()
        start, nbj, _ = s.live()
        i = np.repeat(np.arange(s.n), np.diff(start))
        j = nbj[: start[-1]]
        dx = s.pos[j, 0] - s.pos[i, 0]
        dx -= s.width * np.round(dx / s.width)
        touch = np.hypot(dx, s.pos[j, 1] - s.pos[i, 1]) < s.radius[i] + s.radius[j]
        return start[-1] / s.n, touch.sum() / s.n

    def ns_per_grain_step(gravity):
        state = s.new_state()
        s.save_state(state)
        best = np.inf
        for _ in range(2 * args.repeats):
            s.restore_state(state)
            t0 = time.perf_counter()
            K.run_steps(args.steps, 0.0, model.dt_s, s.grains(), s.tables(), s.lists(), s.wall(),
                        (K.MOTION_HARMONIC_DISPLACEMENT, 0.0, 0.0, 0.0), s.base, s.frame(),
                        (gravity, s.width, s.skin, s.capacity, s.tangential, s.rolling, 0.0, 0.5), s.stats,
                        s.status, s._scratch)  # fmt: skip
            best = min(best, time.perf_counter() - t0)
        s.restore_state(state)
        return best * 1e9 / args.steps / s.n

    rm = float(np.mean(s.radius))
    cases = {"as settled": (1.0, s.gravity), "spread x3": (3.0, 0.0),
             "spread 1/3 skin": (1.0 + s.skin / (3.0 * 2.0 * rm), 0.0)}  # fmt: skip
    res = {}
    for name, (scale, gravity) in cases.items():
        listed, touching = setup(scale)
        res[name] = (ns_per_grain_step(gravity), listed, touching)
        print(f"{name:16s} listed pairs/grain {listed:.2f}, in touch {touching:.2f}: "
              f"{res[name][0]:.2f} ns per grain-step")  # fmt: skip
    s.width = width0
    s.pos[:] = pos0
    rebuild = []
    for _ in range(20):
        t0 = time.perf_counter()
        s.rebuild()
        rebuild.append(time.perf_counter() - t0)
    grain = res["spread x3"][0]
    pair = (res["spread 1/3 skin"][0] - grain) / res["spread 1/3 skin"][1]
    ns, listed, touching = res["as settled"]
    contact = (ns - grain - listed * pair) / touching
    per_grain = min(rebuild) * 1e9 / s.n
    print(f"a grain's row {grain:.2f} ns a step, a listed pair {pair:.2f} ns, a pair in touch "
          f"{contact:.2f} ns more, a rebuild {per_grain:.0f} ns a grain ({s.n} grains)")  # fmt: skip


if __name__ == "__main__":
    main()
