"""Instantiation + initialisation time of the SoilDeposit FMU: first (cold caches) and later.

    python benchmarks/fmu_instantiation.py

    python benchmarks/fmu_instantiation.py --paper   # the paper's 4000-grain deposit

Fresh processes with an empty $SANDFRAME_CACHE: (1) cold (the FMU's packages copied to the
cache, kernels compiled, the deposit settled), (2) warm, and in each (3) a second instance.
The FMU runs the packages it carries from <cache>/code/<hash>/, numba caches beside them, and
the deposits are in the same cache: every host process that uses the FMU shares both.
"""

import json
import os
import subprocess
import sys
import tempfile
import time

CHILD = r"""
import json, os, sys, time
from master.fmu.build import SOIL, ensure_fmu
from master.cosim.component import Component
small = {"width_m": 0.3, "n_layers": 2, "n_grains": 400, "deposit_height_m": 0.4}
params = {} if sys.argv[1:] == ["--paper"] else small
path = ensure_fmu(SOIL)
times = []
for k in range(2):
    t0 = time.perf_counter()
    with Component(path, f"soil{k}", params):
        times.append(time.perf_counter() - t0)
print(json.dumps(times))
sys.stdout.flush()
os._exit(0)
"""


def main():
    env = {**os.environ, "SANDFRAME_CACHE": tempfile.mkdtemp(prefix="sandframe-inst-")}
    out = {}
    for label in ("cold (compile + settle)", "warm"):
        t0 = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-c", CHILD, *sys.argv[1:]], capture_output=True, text=True, env=env
        )
        wall = time.perf_counter() - t0
        inst = json.loads(proc.stdout.strip().splitlines()[-1])
        out[label] = {
            "first_instance_s": inst[0],
            "second_instance_same_process_s": inst[1],
            "process_s": wall,
        }
        print(
            f"{label:<24} first instance {inst[0]:7.2f} s, second in the same process {inst[1]:6.2f} s "
            f"(process {wall:6.1f} s)"
        )
    print(json.dumps(out))


if __name__ == "__main__":
    main()
