"""What shaking sideways costs: vertical, horizontal and two-component shaking of the paper's
4000-grain deposit through the soil core, side by side (master.studies.bench.direction_cost).

    python benchmarks/bench_direction.py [--threads 2] [--steps 60] [--repeats 7]
"""

import argparse
import sys


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2, help="the soil's threads (0: automatic)")
    ap.add_argument("--steps", type=int, default=60, help="communication steps of 1 ms")
    ap.add_argument("--repeats", type=int, default=7, help="alternated repeats, best of each kept")
    args = ap.parse_args()
    from master.studies.bench import direction_cost

    out = direction_cost(steps=args.steps, repeats=args.repeats, threads=args.threads)
    for r in out["rows"]:
        print(f"{r['shaking']:14s} {r['base']:6s} {r['grain_steps_per_s']:.3e} grain-steps/s  "
              f"{r['time_over_vertical']:.3f} x the vertical's time")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
