"""Threads A/B, idle and beside a busy process: grain-steps per second of the 4000-grain deposit.

    python benchmarks/bench_threads.py [--repeats 3] [--steps 400]

Each variant runs in its own process (libgomp reads its environment when it loads), the
variants alternated ``repeats`` times, best kept: threads = 1; threads = 2 with libgomp's
default spinning (GOMP_SPINCOUNT unset by us: we pass the library default 300000); threads = 2
with GOMP_SPINCOUNT=0 (the second thread sleeps while it waits); threads = 0 (automatic). 'loaded' runs the
same beside one `yes > /dev/null` process (a second terminal, a study worker, a CI neighbour).
"""

import argparse
import json
import os
import subprocess
import sys
import time

CHILD = r"""
import json, sys, time
from soil_fmu.config import SoilConfig, Numerics
from soil_fmu.model import SoilModel
threads, steps = int(sys.argv[1]), int(sys.argv[2])
m = SoilModel(SoilConfig(numerics=Numerics(threads=threads)))
m.advance(0.0, 20 * m.dt_s)  # JIT and first list build out of the timing
s = m.system
t0 = time.perf_counter()
s.run(steps, m.time_s, m.dt_s, 0, 4e-4, 2 * 3.141592653589793 * 20.0)
wall = time.perf_counter() - t0
print(json.dumps({"threads_used": s.threads, "grain_steps_per_s": steps * s.n / wall}))
"""

VARIANTS = {
    "1 thread": ("1", {}),
    "2 threads, libgomp spins": ("2", {"GOMP_SPINCOUNT": "300000"}),
    "2 threads, GOMP_SPINCOUNT=0": ("2", {"GOMP_SPINCOUNT": "0"}),
    "automatic (threads = 0)": ("0", {}),
}


def measure(threads: str, env_extra: dict, steps: int) -> dict:
    env = {**os.environ, **env_extra}
    env.pop("OMP_NUM_THREADS", None)
    out = subprocess.run([sys.executable, "-c", CHILD, threads, str(steps)], env=env, capture_output=True,
                         text=True, check=True)  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--steps", type=int, default=400)
    args = ap.parse_args()
    measure("1", {}, 10)  # settle and cache the deposit, compile
    table = {}
    for load in ("idle", "loaded"):
        busy = subprocess.Popen(["yes"], stdout=subprocess.DEVNULL) if load == "loaded" else None
        try:
            time.sleep(0.5)
            best = {k: 0.0 for k in VARIANTS}
            used = {}
            for _ in range(args.repeats):
                for name, (threads, env) in VARIANTS.items():
                    r = measure(threads, env, args.steps)
                    best[name] = max(best[name], r["grain_steps_per_s"])
                    used[name] = r["threads_used"]
            table[load] = {k: {"grain_steps_per_s": v, "threads": used[k]} for k, v in best.items()}
        finally:
            if busy:
                busy.kill()
    print(json.dumps(table, indent=2))
    for load, rows in table.items():
        base = rows["1 thread"]["grain_steps_per_s"]
        for name, r in rows.items():
            g = r["grain_steps_per_s"]
            ratio = g / base
            used = r["threads"]
            print(f"{load:7s} {name:30s} {g:10.3e} grain-steps/s  {ratio:5.2f} x one thread  ({used} used)")


if __name__ == "__main__":
    main()
