"""What the Verlet skin costs: the paper's deposit shaken at several skins, alternated.

    python benchmarks/bench_skin.py [--skins 0.1,0.15,0.2,0.3,0.4] [--duration 0.3] [--repeats 3]
                                    [--threads 1]

The skin (Numerics.skin_ratio, of the mean radius) trades the pairs the force pass visits (every
listed pair, touching or not) against list rebuilds (one when a grain has moved half a skin).
Each skin is its own SoilModel of the same cached deposit (the paper's: dense, 4000 grains,
seed 1), one thread (``--threads``: the force pass's), shaken as the paper's run shakes it
(20 Hz, 0.4 mm) for ``duration`` s in 1 ms communication steps from rest; the skins run
alternated, best of ``repeats``. The report: ns per grain-step with the rebuilds in it,
rebuilds, listed pairs per grain and the share of listed pairs in touch. The physics does not
depend on the skin (a list holds every pair within 2 r_max + skin of each other; missing none
is what the half-skin rule keeps), only the pairs' summation order, which is round-off.
"""

import argparse
import dataclasses
import time

import numpy as np

from master.studies.reproduce import paper_soil
from soil_fmu import kernels as K
from soil_fmu.config import SoilConfig
from soil_fmu.model import SoilModel

PAPER = {**paper_soil(False), "preset": "dense", "excitation_kind": "displacement", "amplitude": 4e-4,
         "frequency_hz": 20.0}  # fmt: skip


def model_at(skin: float, threads: int) -> SoilModel:
    cfg = SoilConfig.from_parameters({**PAPER, "threads": threads})
    cfg = dataclasses.replace(cfg, numerics=dataclasses.replace(cfg.numerics, skin_ratio=skin))
    return SoilModel(cfg)


def shake(model: SoilModel, duration: float, h: float = 1e-3) -> tuple[float, int]:
    """(wall [s], rebuilds) of ``duration`` s from the settled deposit at rest."""
    model.reset()
    rebuilds = 0
    t = 0.0
    t0 = time.perf_counter()
    for _ in range(round(duration / h)):
        model.advance(t, h)
        rebuilds += int(model.system.stats[K.STAT_REBUILDS])
        t += h
    return time.perf_counter() - t0, rebuilds


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--skins", default="0.1,0.15,0.2,0.3,0.4")
    ap.add_argument("--duration", type=float, default=0.3)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    skins = [float(s) for s in args.skins.split(",")]
    models = {s: model_at(s, args.threads) for s in skins}
    for m in models.values():
        shake(m, 0.002)  # compiled, warm
    best = {s: np.inf for s in skins}
    rebuilds = {}
    for _ in range(args.repeats):
        for s in skins:
            wall, rb = shake(models[s], args.duration)
            best[s] = min(best[s], wall)
            rebuilds[s] = rb
    print(f"paper's deposit, {args.duration} s of 20 Hz shaking, threads {args.threads}, "
          f"best of {args.repeats}, alternated")  # fmt: skip
    print("skin/r   ns/grain-step  rebuilds  listed pairs/grain  in touch")
    for s in skins:
        m = models[s]
        sy = m.system
        start = sy.pairs()[0]
        listed = int(start[sy.n]) / sy.n
        touching = len(sy.contact_pairs()[0]) / sy.n
        ns = best[s] / m.grain_steps * 1e9  # the last shake's grain-steps (reset zeroes the count)
        print(f"{s:6.3f}   {ns:12.2f}  {rebuilds[s]:8d}  {listed:18.2f}  {touching / listed:8.0%}")


if __name__ == "__main__":
    main()
