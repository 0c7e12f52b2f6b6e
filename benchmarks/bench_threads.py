"""Threads A/B, idle and beside a busy process, as a run uses them: grain-steps per second.

    python benchmarks/bench_threads.py [--grains 4000] [--repeats 3] [--duration 0.1] [--paper]

Each variant runs in its own process, a soil run advanced one 1 ms communication step at a time
(SoilModel.advance, as the FMU and the master do) for ``duration`` seconds of simulated time;
the variants alternated ``repeats`` times, best kept: the plain serial pass (chunks = 1, what
threads = 1 ran before the chunked pass), threads = 1, threads = 2 and automatic (threads = 0:
soil_fmu.threads), whose share of threaded calls and switches are shown. 'loaded' runs the
same beside one `yes > /dev/null` process (a second terminal, a study worker, a CI neighbour).
``--paper``: the paper's run's soil instead (example2_frame_surface: its 4000-grain deposit and
its bedrock motion from rest, the top of the column flying and landing), timed over
``duration`` seconds from the start.
"""

import argparse
import json
import os
import subprocess
import sys
import time

CHILD = r"""
import json, sys, time
from soil_fmu.config import SoilConfig
from soil_fmu.model import SoilModel
threads, grains, duration = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
paper = sys.argv[4] == "paper"
plain = threads < 0
p = {"threads": max(threads, 0), "excitation_kind": "displacement"}
if paper:
    from master.cosim.scene import load
    p = {**load("example2_frame_surface").soil_parameters(), "threads": max(threads, 0)}
elif grains != 4000:  # the paper's deposit, or a small column of the default scene's sand
    p.update(n_grains=grains, deposit_height_m=0.4 * grains / 400, width_m=0.3)
m = SoilModel(SoilConfig.from_parameters(p))
s = m.system
if plain:
    s.set_threads(1, chunks=1)
h = 1e-3
for k in range(5):  # JIT and first list builds out of the timing
    m.advance(m.time_s, h)
steps0 = m.grain_steps
t0 = time.perf_counter()
for k in range(round(duration / h)):
    m.advance(m.time_s, h)
wall = time.perf_counter() - t0
ch = s.chooser
out = {"grain_steps_per_s": (m.grain_steps - steps0) / wall}
if ch is not None:
    calls = sum(ch.calls.values())
    out.update(threaded_share=ch.calls[True] / max(calls, 1), switches=ch.switches, trials=ch.trials)
print(json.dumps(out))
"""

VARIANTS = {
    "plain serial pass": "-1",
    "threads = 1": "1",
    "threads = 2": "2",
    "automatic (threads = 0)": "0",
}


def measure(threads: str, grains: int, duration: float, paper: bool = False) -> dict:
    env = {**os.environ}
    env.pop("OMP_NUM_THREADS", None)
    out = subprocess.run([sys.executable, "-c", CHILD, threads, str(grains), str(duration),
                          "paper" if paper else "column"], env=env, capture_output=True, text=True,
                         check=True)  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--grains", type=int, default=4000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--duration", type=float, default=0.1, help="simulated seconds per variant")
    ap.add_argument("--paper", action="store_true", help="the paper's run's soil (4000 grains)")
    args = ap.parse_args()
    if args.paper:
        args.grains = 4000
    measure("1", args.grains, 0.005, args.paper)  # settle and cache the deposit, compile
    table = {}
    for load in ("idle", "loaded"):
        busy = subprocess.Popen(["yes"], stdout=subprocess.DEVNULL) if load == "loaded" else None
        try:
            time.sleep(0.5)
            best = {}
            for _ in range(args.repeats):
                for name, threads in VARIANTS.items():
                    r = measure(threads, args.grains, args.duration, args.paper)
                    if name not in best or r["grain_steps_per_s"] > best[name]["grain_steps_per_s"]:
                        best[name] = r
            table[load] = best
        finally:
            if busy:
                busy.kill()
    print(json.dumps({"grains": args.grains, "paper": args.paper, **table}, indent=2))
    for load, rows in table.items():
        base = rows["threads = 1"]["grain_steps_per_s"]
        for name, r in rows.items():
            g = r["grain_steps_per_s"]
            extra = ""
            if "threaded_share" in r:
                extra = f"  ({100 * r['threaded_share']:.0f} % of calls threaded, {r['switches']} switches)"
            print(f"{args.grains:6d} grains {load:7s} {name:26s} {g:10.3e} grain-steps/s  "
                  f"{g / base:5.2f} x threads = 1{extra}")  # fmt: skip


if __name__ == "__main__":
    main()
