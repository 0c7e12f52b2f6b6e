"""Study throughput: two Dask worker processes against the same members one after another.

    python benchmarks/bench_study.py [--seeds 2] [--duration 0.5] [--grains 4000] [--repeats 2]

Members: the paper's deposit (4000 grains, 1.9 m, dense) under the damaged four-storey frame,
``seeds`` packing samples x two bedrock amplitudes, each its own soil run. The deposits are
settled (and numba's cache warmed) first, outside the timings, as a user's second study would
find them. Then, alternated ``repeats`` times in this one run (best of each kept): serial with
threads = 1, serial with threads = 2 (the best single-run setting on an idle machine, docs/guide/studies.md:
threads), and a local cluster of two worker processes with one thread each. Reports the
ratios, grain-steps per second, the per-member overhead (FMU start and deposit load, result
transfer) as a share of the member's wall time, and each worker's peak memory.
"""

import argparse
import json
import resource
import shutil
import sys
import tempfile
import time
import tomllib
from pathlib import Path

from master.studies.executor import local_cluster
from master.studies.members import parse_study
from master.studies.study import run_study, study_dir

SCENE = """
[run]
duration_s = {duration}
step_s = 1e-3

[bedrock]
kind = "displacement"
amplitude = 4e-4
frequency_hz = 20.0

[soil]
width_m = 1.0
n_layers = 4
n_grains = {grains}
deposit_height_m = 1.9
preset = "dense"
threads = {threads}

[structure]
structure_kind = "frame"
storey_crack_depth_ratios = "0.6"

[study]
seeds = {seeds}
grid = {{ "bedrock.amplitude" = [3e-4, 4e-4] }}
"""


def study_of(tmp: Path, name: str, **kw):
    text = SCENE.format(**kw)
    return parse_study(tomllib.loads(text), name=name, base_dir=tmp)


def grain_steps(folder: Path) -> float:
    total = 0.0
    for f in (folder / "members").glob("*.json"):
        rec = json.loads(f.read_text())
        info = rec["info"]
        if rec["status"] != "ok":
            raise RuntimeError(f"member {rec['key']} {rec['status']}: {rec['message']}")
        total += info["n_grains"] * rec["scene"]["run"]["duration_s"] / info["dem_dt_s"]
    return total


def member_overheads(folder: Path) -> list[dict]:
    out = []
    for f in sorted((folder / "members").glob("*.json")):
        rec = json.loads(f.read_text())
        t = rec["timing_unix_s"]
        wall = t["ended"] - t["started"]
        start = rec["info"]["startup_wall_s"]
        transfer = t["received"] - t["ended"]
        out.append({"wall_s": wall, "cpu_s": rec["cpu_s"], "fmu_start_s": start, "transfer_s": transfer,
                    "overhead_pct": 100.0 * (start + transfer) / wall})  # fmt: skip
    return out


LABELS = ("serial, threads = 1", "serial, threads = 2", "2 Dask workers x 1 thread")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--duration", type=float, default=0.5, help="simulated time per member [s]")
    ap.add_argument("--grains", type=int, default=4000)
    ap.add_argument("--repeats", type=int, default=2, help="alternated repeats; the best of each is kept")
    ap.add_argument("--out", default="docs/bench", help="folder for bench_study.json")
    args = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="bench_study_"))
    common = {"seeds": args.seeds, "grains": args.grains}
    try:
        warm = study_of(tmp, "warm", duration=0.01, threads=1, **common)
        t = time.perf_counter()
        run_study(warm, study_dir(tmp, "warm"), serial=True, progress=False, plots=False)
        print(f"deposits settled / found and caches warm in {time.perf_counter() - t:.0f} s", file=sys.stderr)
        rows = {label: {"wall_s_each": []} for label in LABELS}
        for rep in range(args.repeats):  # alternated: the machine is shared and its speed drifts
            for label, threads in (("serial, threads = 1", 1), ("serial, threads = 2", 2)):
                s = study_of(tmp, f"serial{threads}-{rep}", duration=args.duration, threads=threads, **common)
                t = time.perf_counter()
                run_study(s, study_dir(tmp, s.name), serial=True, progress=False, plots=False)
                rows[label]["wall_s_each"].append(time.perf_counter() - t)
                rows[label]["grain_steps"] = grain_steps(study_dir(tmp, s.name))
                print(f"{label}: {rows[label]['wall_s_each'][-1]:.1f} s", file=sys.stderr)
            t = time.perf_counter()
            cluster = local_cluster(2)
            cluster_start = time.perf_counter() - t
            try:
                s = study_of(tmp, f"dask2-{rep}", duration=args.duration, threads=1, **common)
                t = time.perf_counter()
                run_study(s, study_dir(tmp, s.name), scheduler=cluster.scheduler_address, progress=False,
                          plots=False)  # fmt: skip
                wall = time.perf_counter() - t
                from distributed import Client

                with Client(cluster.scheduler_address) as c:
                    peak_rss = c.run(lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)
            finally:
                cluster.close()
            folder = study_dir(tmp, s.name)
            row = rows[LABELS[2]]
            row["wall_s_each"].append(wall)
            row["grain_steps"] = grain_steps(folder)
            row["cluster_start_s"] = cluster_start
            row["worker_peak_rss_MB"] = sorted(round(v / 2**20) for v in peak_rss.values())
            row["members"] = member_overheads(folder)
            print(f"{LABELS[2]}: {wall:.1f} s", file=sys.stderr)
        for row in rows.values():
            row["wall_s"] = min(row["wall_s_each"])
            row["grain_steps_per_s"] = row.pop("grain_steps") / row["wall_s"]
        wall = rows[LABELS[2]]["wall_s"]
        base1 = rows["serial, threads = 1"]["wall_s"]
        base2 = rows["serial, threads = 2"]["wall_s"]
        result = {
            "members": len(s.members),
            "grains": args.grains,
            "duration_s": args.duration,
            "rows": rows,
            "speedup_vs_serial_threads1": base1 / wall,
            "speedup_vs_serial_threads2": base2 / wall,
            "overhead_pct_max": max(m["overhead_pct"] for m in rows[LABELS[2]]["members"]),
        }
        print(json.dumps(result, indent=2))
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "bench_study.json").write_text(json.dumps(result, indent=2))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
