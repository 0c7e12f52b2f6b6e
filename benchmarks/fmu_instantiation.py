"""Instantiation + initialisation time of the SoilDeposit FMU: first (cold caches) and later.

    python benchmarks/fmu_instantiation.py

Runs three fresh processes: (1) with the numba cache of soil_fmu removed and an empty
deposit cache (compile + settle), (2) with both caches warm, and in that process (3) a
second instance. The numba cache lives in soil_fmu/__pycache__ beside the installed
sources, and the deposits in $SANDFRAME_CACHE, so every FMU instance shares both.
"""

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CHILD = r"""
import json, os, sys, time
from master.build import SOIL, ensure_fmu
from master.component import Component
params = {"width_m": 0.3, "n_layers": 2, "n_grains": 400, "deposit_height_m": 0.4}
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
    import soil_fmu

    cache = Path(soil_fmu.__file__).parent / "__pycache__"
    env = {**os.environ, "SANDFRAME_CACHE": tempfile.mkdtemp(prefix="sandframe-inst-")}
    for f in cache.glob("*.nb[ic]"):
        f.unlink()
    out = {}
    for label in ("cold (compile + settle)", "warm"):
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, env=env)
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
