"""How much a one-ulp change of the communication times moves the soil's surface signal.

    python benchmarks/clock_sensitivity.py

Engines that count time in integer nanoseconds (libcosim, ecos) pass t_k = k*1e6/1e9,
which differs from our t_k = k*1e-3 by an ulp at some steps. This justifies the tolerance
of tests/fmu/test_third_party.py.
"""

import os

import numpy as np

from soil_fmu.slave import SoilDeposit


def run(timefn):
    s = SoilDeposit(instance_name="x")
    for k, v in dict(width_m=0.25, n_layers=2, n_grains=240, deposit_height_m=0.3, amplitude=1e-4).items():
        setattr(s, k, v)
    s.exit_initialization_mode()
    out = []
    for k in range(50):
        s.do_step(timefn(k), 1e-3)
        out.append(s.surface_acceleration)
    return np.array(out)


a = run(lambda k: k * 1e-3)
b = run(lambda k: (k * 1000000) / 1e9)
c = run(lambda k: k * 1e-3)
print("same twice:", np.max(np.abs(a - c)))
print("time 1-ulp differences:", sum((k * 1e-3) != (k * 1000000) / 1e9 for k in range(50)))
d = np.abs(a - b) / np.max(np.abs(a))
print("divergence rel to peak:", d[:12].max(), d.max())
os._exit(0)
