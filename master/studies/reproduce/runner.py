"""Running the paper's examples: once each (``reproduce``), or over packing seeds on Dask
with every finished run kept as it comes (``reproduce_seeds``)."""

import json
import sys
import zipfile
from pathlib import Path

import numpy as np

from master.analysis.stats import T_INTERVAL
from master.cosim.run import run_cosim
from master.output.plots import plot_reproduce
from sandframe_common.atomic import atomic_write
from sandframe_common.errors import ConfigError, SimulationError, warn

from ..executor import Progress, build_fmus_bytes, execute
from ..members import code_version, key_hash
from ..study import StudyLock
from .metrics import STEADY_KEYS, density_of, seeded_rows, trend_rows
from .scenario import COLUMN_RATIOS, PRESETS, TOP, bedrock, frames, paper_soil, plan, step_s, structures
from .scenario import duration_s as example_duration_s
from .tables import plain, table, write_seed_table


def reproduce(out_dir: Path, quick: bool = False, progress: bool = True, duration_s: float | None = None,
              ramp_cycles: int = 0, steady_from_s: float | None = None,
              n_grains: int | None = None):  # fmt: skip
    """Run the paper's examples once each and write the trend table against the paper's reported trends."""
    out_dir = Path(out_dir)
    duration = duration_s or example_duration_s(quick)
    steady_from = 0.5 * duration if steady_from_s is None else float(steady_from_s)
    if not 0.0 <= steady_from < duration:
        raise ConfigError(
            f"steady_from_s = {steady_from!r} s is not allowed: expected 0 <= steady_from_s < {duration} s"
        )
    deposit = paper_soil(quick, n_grains)
    runs = {"bedrock": run_cosim(plan("bedrock", None, duration, frames(), ramp_cycles), progress)}
    for preset in PRESETS:
        soil = {**deposit, "preset": preset}
        runs[preset] = run_cosim(plan(preset, soil, duration, structures(), ramp_cycles), progress)
    for name, r in runs.items():
        if not r.complete:
            raise SimulationError(f"reproduce: run {name!r} failed: {r.message}")
    rows = trend_rows(runs, duration)
    rows["bedrock_start"] = (
        f"cosine ramp over {ramp_cycles} cycles" if ramp_cycles else "impulsive (the paper's)"
    )
    rows["steady_from_s"] = steady_from
    rows["steady"] = {k: v for k, v in trend_rows(runs, duration, steady_from).items() if k in STEADY_KEYS}
    rows["preset_density"] = {p: density_of([runs[p].info.get("deposit")]) for p in PRESETS}
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "reproduce.json").write_text(json.dumps(rows, indent=2))
    (out_dir / "reproduce.md").write_text(table(rows))
    plot_reproduce(
        runs,
        COLUMN_RATIOS,
        PRESETS,
        TOP,
        [rows["column_tip_peak_displacement_vs_ah_m"][f"{r:.1f}"] for r in COLUMN_RATIOS],
        out_dir,
    )
    return rows


def _member_runs(results: dict, key: str):
    from types import SimpleNamespace

    r = results[key]
    if r["status"] != "ok":
        raise SimulationError(f"reproduce: run {key!r} failed: {r['message']}")
    return SimpleNamespace(time_s=r["time_s"], signals=r["signals"], info=r.get("info", {}),
                           wall_s=r.get("wall_s"), complete=True)  # fmt: skip


def machine() -> dict:
    """What ran the table: the CPU and the libraries that compile and sum its numbers. The same
    seed settles to the same deposit on one kind of machine, not across them (numba compiles for
    the host CPU; docs/validation/paper.md, "Same seed, same deposit?"), so a table says where it was made."""
    import platform

    import numba

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "numba": numba.__version__, "numpy": np.__version__,
            "python": platform.python_version()}  # fmt: skip


def run_file(runs_dir: Path, key: str, job: dict, code: str) -> Path:
    """Where a finished run of reproduce --seeds is kept: named by its job key and a hash of what
    it runs (the soil and structures, duration, outputs) and of the code (members.code_version),
    so a changed run or a changed model is run again, never read back under an old name."""
    fp = key_hash({"data": job["data"], "variants": job["variants"], "code": code})
    return Path(runs_dir) / f"{key}-{fp}.npz"


def save_run(path: Path, res: dict) -> None:
    """A finished run's result (time, signals, info) as one .npz, written atomically; only an ok
    run is kept (a failed or interrupted one runs again next time)."""
    if res.get("status") != "ok":
        return
    names = list(res["signals"])
    meta = {k: res.get(k) for k in ("status", "message", "info", "wall_s")}
    meta["signals"] = names
    arrays = {f"s{k}": np.asarray(res["signals"][n]) for k, n in enumerate(names)}

    def write(tmp):
        with open(tmp, "wb") as f:
            np.savez(
                f, time_s=np.asarray(res["time_s"]), meta=np.array(json.dumps(meta, default=plain)), **arrays
            )

    atomic_write(path, write, make_parents=True)


def load_run(path: Path) -> dict | None:
    """A kept run, or None when there is none; a file that cannot be read back (cut short, not
    ours) is warned of and run again - never taken for a result."""
    path = Path(path)
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            signals = {n: z[f"s{k}"] for k, n in enumerate(meta["signals"])}
            time_s = z["time_s"]
        if meta.get("status") != "ok" or not all(np.all(np.isfinite(v)) for v in signals.values()):
            raise ValueError("not a complete run")
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as e:
        warn(f"reproduce: the kept run {str(path)!r} cannot be read back ({e}); it runs again")
        return None
    return {"status": "ok", "message": meta.get("message", ""), "time_s": time_s, "signals": signals,
            "info": meta.get("info") or {}, "wall_s": meta.get("wall_s")}  # fmt: skip


def run_kept(jobs: dict, out_dir: Path, progress, what: str, **where) -> tuple[dict, str]:
    """Run ``jobs`` (study members) under ``out_dir``'s lock, each finished run kept in
    ``out_dir/runs`` as it comes (named by its job and the code version) and taken back by the
    same command instead of run again: Ctrl-C or a killed driver loses no finished run. Returns
    the results by job key and the code version they were made with."""
    out_dir.mkdir(parents=True, exist_ok=True)
    runs_dir = out_dir / "runs"
    code = code_version()
    files = {key: run_file(runs_dir, key, job, code) for key, job in jobs.items()}
    with StudyLock(out_dir, "sandframe reproduce"):  # a second one into this folder is refused
        results = {key: r for key in jobs if (r := load_run(files[key])) is not None}
        todo = {key: job for key, job in jobs.items() if key not in results}
        if progress:
            print(f"{what}: {len(jobs)} runs, {len(results)} kept from before in {runs_dir}, "
                  f"{len(todo)} to run", file=sys.stderr)  # fmt: skip
        prog = Progress(len(jobs), len(results), progress, what="reproduce", unit="runs")

        def on_result(key, res):
            save_run(files[key], res)
            results[key] = res
            prog.update(
                [{"key": key, "status": res["status"], "message": res.get("message", ""), "point": {}}]
            )

        if todo:
            try:
                execute(todo, on_result, fmus=build_fmus_bytes(True, True), **where)
            except KeyboardInterrupt:
                done = sum(1 for k in jobs if k in results and results[k]["status"] == "ok")
                print(f"{what}: interrupted; {done} of {len(jobs)} runs kept in {runs_dir}: the same "
                      "command goes on from them", file=sys.stderr)  # fmt: skip
                raise
    return results, code


def reproduce_seeds(out_dir: Path, seeds: int, quick: bool = False, duration_s: float | None = None,
                    progress: bool = True, steady_from_s: float | None = None, n_grains: int | None = None,
                    first_seed: int = 1, **where) -> dict:  # fmt: skip
    """The trend table as mean +- 95 % CI over ``seeds`` packing samples per preset.

    The samples are the packing seeds first_seed .. first_seed + seeds - 1, so that a table
    can be grown by the seeds it lacks and the parts joined (merge_seed_tables): a level that
    costs hours need not be rerun from seed 1.

    Each (preset, seed) is one soil run driving every structure; the structure-only bedrock run
    has no packing sample and runs once. A row's value is computed within each seed, then its
    mean and Student-t CI over the seeds; its sign is *resolved* when that CI excludes the
    reference (1 for a ratio, 0 for a change). Every row twice: over the whole run and over the
    steady window [steady_from_s, end] (default: the second half). ``where``: workers /
    scheduler / serial, as for ``sandframe study`` (master.studies.executor.execute)."""
    out_dir = Path(out_dir)
    duration = duration_s or example_duration_s(quick)
    steady_from = 0.5 * duration if steady_from_s is None else float(steady_from_s)
    keep = ["surface_acceleration", "bedrock_acceleration", f"{TOP}.displacement", f"{TOP}.acceleration"]
    base = {
        "run": {"duration_s": duration, "step_s": step_s()},
        "bedrock": bedrock(),
        "outputs": {"signals": keep},
    }
    frame_keep = [f"{TOP}.displacement", f"{TOP}.acceleration"]
    on_bedrock = {**base, "outputs": {"signals": [*frame_keep, "bedrock_acceleration"]}}
    jobs = {"bedrock": {"name": "bedrock", "data": on_bedrock, "variants": frames(), "base_dir": None}}
    deposit = paper_soil(quick, n_grains)
    seed_list = list(range(int(first_seed), int(first_seed) + int(seeds)))
    for preset in PRESETS:
        for seed in seed_list:
            soil = {**deposit, "preset": preset, "seed": seed}
            jobs[f"{preset}-seed{seed}"] = {"name": preset, "data": {**base, "soil": soil},
                                            "variants": structures(), "base_dir": None}  # fmt: skip
    results, code = run_kept(jobs, out_dir, progress, "reproduce", **where)
    per_seed, per_seed_steady = [], []
    for seed in seed_list:
        runs = {"bedrock": _member_runs(results, "bedrock")}
        runs.update({p: _member_runs(results, f"{p}-seed{seed}") for p in PRESETS})
        per_seed.append(trend_rows(runs, duration))
        per_seed_steady.append(trend_rows(runs, duration, steady_from))
    rows = seeded_rows(per_seed, "") + seeded_rows(per_seed_steady, f" [steady, from {steady_from:.3g} s]")
    density = {
        p: density_of([(results[f"{p}-seed{s}"].get("info") or {}).get("deposit") for s in seed_list])
        for p in PRESETS
    }
    b = per_seed[0]
    out = {
        "seeds": seeds,
        "seed_list": seed_list,
        "code_version": code,
        "machine": machine(),
        "quick": quick,
        "duration_s": duration,
        "deposit": deposit,
        "confidence": f"{T_INTERVAL}, over the seeds",
        "steady_from_s": steady_from,
        "rows": rows,
        "bedrock_only": {
            k: b[k]
            for k in ("frame_damaged_vs_intact_bedrock_pct", "frame_acc_damaged_vs_intact_bedrock_pct")
        },
        "frequencies_hz": b["frequencies_hz"],
        "preset_density": density,
    }
    write_seed_table(out, out_dir)
    return out
