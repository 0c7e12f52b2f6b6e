"""DEM throughput in grain-steps per second for deposits of several sizes.

python benchmarks/bench_dem.py [n_grains ...]     (default 500 4000 16000)
"""

import sys
import time

from soil_fmu.config import Deposit, SoilConfig, default_layers
from soil_fmu.model import SoilModel


def bench(n, sim_s=0.02):
    height = 1.9 * (n / 4000) ** 0.5
    width = 1.0 * (n / 4000) ** 0.5
    cfg = SoilConfig(
        deposit=Deposit(width_m=width, layers=default_layers(n_grains=n, height_m=height, width_m=width))
    )
    t0 = time.perf_counter()
    model = SoilModel(cfg)
    t_init = time.perf_counter() - t0
    h = 1e-3
    model.advance(0.0, h)  # warm
    steps0 = model.grain_steps
    t0 = time.perf_counter()
    k = 1
    while k * h < sim_s:
        model.advance(k * h, h)
        k += 1
    el = time.perf_counter() - t0
    return n, (model.grain_steps - steps0) / el, model.dt_s, t_init, model.from_cache


if __name__ == "__main__":
    sizes = [int(a) for a in sys.argv[1:]] or [500, 4000, 16000]
    print(f"{'grains':>8}{'grain-steps/s':>16}{'dt [s]':>12}{'init [s]':>10}  cached")
    for n in sizes:
        n, rate, dt, t_init, cached = bench(n)
        print(f"{n:>8}{rate:>16.3g}{dt:>12.3g}{t_init:>10.1f}  {cached}")
