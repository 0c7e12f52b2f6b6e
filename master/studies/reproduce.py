"""``sandframe reproduce``: the paper's examples and a table against its reported trends.

One soil run per sand preset drives, through the same surface signal, the four-storey frame
intact and damaged (a/h = 0.6) and the 3 m column over an a/h sweep; one run without soil
drives the frames with the bedrock motion (accelerogram 1). What our physics gives is
reported as it is, with the natural frequencies next to the 20 Hz excitation that explain it.

Every row twice: over the whole run (what the paper's peaks are) and over the steady window
[steady_from_s, end] (default: the second half of the run), where the start's transient - the
paper's impulsive start launches the surface grains - has decayed. ``ramp_cycles`` > 0 starts
the bedrock with a cosine ramp instead (issue 12).
"""

import json
import sys
import zipfile
from pathlib import Path

import numpy as np

from master.analysis.signals import fourier_ratio_at, top_node
from master.analysis.stats import mean_ci
from master.cosim.run import run_cosim
from master.cosim.scene import Plan, frame_outputs
from master.output.plots import plot_reproduce
from sandframe_common.atomic import atomic_write
from sandframe_common.errors import ConfigError, SimulationError, warn
from sandframe_common.motion import DEFAULT_FREQUENCY_HZ
from soil_fmu.config import SoilConfig

from .accuracy import consistent_material
from .executor import Progress, build_fmus_bytes, execute
from .members import code_version, key_hash
from .study import StudyLock

PAPER = {
    "frame_damaged_vs_intact_bedrock_pct": 34.73,
    "frame_damaged_vs_intact_surface_pct": 32.33,
    "frame_acc_damaged_vs_intact_bedrock_pct": 28.25,
    "dense_vs_loose_pct": 30.61,
}
COLUMN_RATIOS = (0.0, 0.2, 0.4, 0.6, 0.8)
PRESETS = ("dense", "medium", "loose")
TOP = top_node(frame_outputs())  # the frame FMU's top output node


def paper_soil(quick: bool, n_grains: int | None = None) -> dict:
    """The soil of the paper's examples (or the quick 400-grain deposit); with ``n_grains``, the
    same column of the same sand in that many grains: k_n, k_s scaled by r / r_ref, r_ref the
    mean radius of the paper's grain count (soil.stiffness_reference_radius_m), so a finer level
    resolves the paper's continuum instead of making a stiffer one (README "Is the paper's 4000
    enough?")."""
    soil = (
        {"width_m": 0.3, "n_layers": 4, "n_grains": 400, "deposit_height_m": 0.4}
        if quick
        else {"width_m": 1.0, "n_layers": 4, "n_grains": 4000, "deposit_height_m": 1.9}
    )
    if n_grains is None or int(n_grains) == soil["n_grains"]:
        return soil
    soil = {**consistent_material(soil), "n_grains": int(n_grains)}  # as the accuracy ladder refines
    try:  # a bad count refused here, before any run, not by every run on the workers
        SoilConfig.from_parameters(soil)
    except ConfigError as e:
        raise ConfigError(f"reproduce --grains: {e}") from None
    return soil


def structures() -> dict[str, dict]:
    """The frames and columns of the paper's examples, by label."""
    out = {
        "frame_intact": {"structure_kind": "frame", "storey_crack_depth_ratios": "0"},
        "frame_damaged": {"structure_kind": "frame", "storey_crack_depth_ratios": "0.6"},
    }
    for r in COLUMN_RATIOS:
        out[f"column_ah{r:.1f}"] = {
            "structure_kind": "column",
            "column_elements": 10,
            "column_crack_depth_ratio": r,
            "column_crack_element": 0,
        }
    return out


def plan(name, soil, duration_s, variants, ramp_cycles: int = 0) -> Plan:
    """The plan of one reproduction run (validated like a scene): the soil (None: on bedrock),
    its structures by label, and only the signals the trend table reads."""
    p = Plan(
        name=name,
        duration_s=duration_s,
        step_s=1e-3,
        soil=soil,
        variants=variants,
        structure=next(iter(variants.values())) if variants else None,
    )
    keep = ("surface_acceleration", "bedrock_acceleration")
    top = top_node(p.available_signals())
    signals = tuple(
        s
        for s in p.available_signals()
        if s in keep or s.endswith((f"{top}.displacement", f"{top}.acceleration"))
    )
    return p.with_changes(
        bedrock={**p.bedrock, "ramp_cycles": ramp_cycles}, signals=signals, signals_are_default=False
    )


def _window(result, t_from):
    t = np.asarray(result.time_s)
    return slice(None) if t_from is None else slice(int(np.searchsorted(t, t_from - 1e-12)), None)


def peak(result, key, t_from=None):
    """Peak |signal| of a run, over the whole run or from ``t_from``."""
    return float(np.max(np.abs(np.asarray(result.signals[key])[_window(result, t_from)])))


def spectral_ratio_at(result, f_hz, t_from=None):
    """Fourier ratio surface/bedrock at ``f_hz``, over the whole run or from ``t_from``."""
    sig, w = result.signals, _window(result, t_from)
    return fourier_ratio_at(
        np.asarray(result.time_s)[w],
        np.asarray(sig["surface_acceleration"])[w],
        np.asarray(sig["bedrock_acceleration"])[w],
        f_hz,
    )


def pct(a, b):
    """Change from ``b`` to ``a`` in percent of ``b``."""
    return 100.0 * (a - b) / b


def reproduce(out_dir: Path, quick: bool = False, progress: bool = True, duration_s: float | None = None,
              ramp_cycles: int = 0, steady_from_s: float | None = None,
              n_grains: int | None = None):  # fmt: skip
    """Run the paper's examples once each and write the trend table against MODEL.md."""
    out_dir = Path(out_dir)
    duration = duration_s or (0.5 if quick else 3.0)
    steady_from = 0.5 * duration if steady_from_s is None else float(steady_from_s)
    if not 0.0 <= steady_from < duration:
        raise ConfigError(
            f"steady_from_s = {steady_from!r} s is not allowed: expected 0 <= steady_from_s < {duration} s"
        )
    frames = {k: v for k, v in structures().items() if k.startswith("frame")}
    deposit = paper_soil(quick, n_grains)
    runs = {"bedrock": run_cosim(plan("bedrock", None, duration, frames, ramp_cycles), progress)}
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
    rows["preset_density"] = {p: _density_of([runs[p].info.get("deposit")]) for p in PRESETS}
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


def trend_rows(runs: dict, duration: float, t_from: float | None = None) -> dict:
    """The trend table's numbers from one bedrock run and one run per preset; peaks over
    [t_from, end] (None: the whole run)."""
    d = runs["dense"]

    def pk(result, key):
        return peak(result, key, t_from)

    col_peaks = [pk(d, f"column_ah{r:.1f}/{TOP}.displacement") for r in COLUMN_RATIOS]
    b = runs["bedrock"]
    return {
        "amplification_peak_surface_over_bedrock": {
            p: pk(runs[p], "surface_acceleration") / pk(runs[p], "bedrock_acceleration") for p in PRESETS
        },
        "amplification_fourier_at_20hz": {
            p: spectral_ratio_at(runs[p], DEFAULT_FREQUENCY_HZ, t_from) for p in PRESETS
        },
        "column_tip_peak_displacement_vs_ah_m": dict(
            zip([f"{r:.1f}" for r in COLUMN_RATIOS], col_peaks, strict=True)
        ),
        "column_displacement_grows_with_ah": bool(np.all(np.diff(col_peaks) > 0)),
        "frame_damaged_vs_intact_bedrock_pct": pct(
            pk(b, f"frame_damaged/{TOP}.displacement"), pk(b, f"frame_intact/{TOP}.displacement")
        ),
        "frame_acc_damaged_vs_intact_bedrock_pct": pct(
            pk(b, f"frame_damaged/{TOP}.acceleration"), pk(b, f"frame_intact/{TOP}.acceleration")
        ),
        "frame_damaged_vs_intact_surface_pct": pct(
            pk(d, f"frame_damaged/{TOP}.displacement"), pk(d, f"frame_intact/{TOP}.displacement")
        ),
        "surface_vs_bedrock_signal_damaged_frame_pct": pct(
            pk(d, f"frame_damaged/{TOP}.displacement"), pk(b, f"frame_damaged/{TOP}.displacement")
        ),
        "dense_vs_loose_pct": pct(
            pk(d, f"frame_damaged/{TOP}.displacement"),
            pk(runs["loose"], f"frame_damaged/{TOP}.displacement"),
        ),
        "frequencies_hz": d.info.get("frequencies_hz", {}),
        "deposit": {
            p: {k: runs[p].info.get(k) for k in ("n_grains", "mass_model", "settled_height_m", "dem_dt_s")}
            for p in PRESETS
        },
        "duration_s": duration,
        "wall_s": {k: r.wall_s for k, r in runs.items()},
    }


STEADY_KEYS = (
    "amplification_peak_surface_over_bedrock", "amplification_fourier_at_20hz",
    "column_tip_peak_displacement_vs_ah_m", "column_displacement_grows_with_ah",
    "frame_damaged_vs_intact_bedrock_pct", "frame_acc_damaged_vs_intact_bedrock_pct",
    "frame_damaged_vs_intact_surface_pct", "surface_vs_bedrock_signal_damaged_frame_pct",
    "dense_vs_loose_pct",
)  # fmt: skip

# --------------------------------------------------------------------------- over packing seeds

# Trend rows and the value their sign is judged against (a ratio against 1, a change against 0).
SEEDED_ROWS = (
    ("motion amplifies bedrock -> surface, peak acc. ratio, {p}", "amplification_peak_surface_over_bedrock",
     PRESETS, 1.0, "> 1"),
    ("Fourier ratio surface/bedrock at 20 Hz, {p}", "amplification_fourier_at_20hz", PRESETS, 1.0, "> 1"),
    ("frame damaged vs intact, peak top disp., surface signal [%]", "frame_damaged_vs_intact_surface_pct",
     None, 0.0, "+32.33 %"),
    ("damaged frame: surface-driven vs bedrock-driven peak disp. [%]",
     "surface_vs_bedrock_signal_damaged_frame_pct", None, 0.0, "larger"),
    ("dense vs loose, damaged frame peak disp. [%]", "dense_vs_loose_pct", None, 0.0, "+30.61 %"),
)  # fmt: skip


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
    the host CPU; README "Same seed, same deposit?"), so a table says where it was made."""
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
                f, time_s=np.asarray(res["time_s"]), meta=np.array(json.dumps(meta, default=_plain)), **arrays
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
    duration = duration_s or (0.5 if quick else 3.0)
    steady_from = 0.5 * duration if steady_from_s is None else float(steady_from_s)
    keep = ["surface_acceleration", "bedrock_acceleration", f"{TOP}.displacement", f"{TOP}.acceleration"]
    base = {"run": {"duration_s": duration, "step_s": 1e-3}, "outputs": {"signals": keep}}
    frames = {k: v for k, v in structures().items() if k.startswith("frame")}
    frame_keep = [f"{TOP}.displacement", f"{TOP}.acceleration"]
    bedrock = {**base, "outputs": {"signals": [*frame_keep, "bedrock_acceleration"]}}
    jobs = {"bedrock": {"name": "bedrock", "data": bedrock, "variants": frames, "base_dir": None}}
    deposit = paper_soil(quick, n_grains)
    seed_list = list(range(int(first_seed), int(first_seed) + int(seeds)))
    for preset in PRESETS:
        for seed in seed_list:
            soil = {**deposit, "preset": preset, "seed": seed}
            jobs[f"{preset}-seed{seed}"] = {"name": preset, "data": {**base, "soil": soil},
                                            "variants": structures(), "base_dir": None}  # fmt: skip
    out_dir.mkdir(parents=True, exist_ok=True)
    runs_dir = out_dir / "runs"
    code = code_version()
    files = {key: run_file(runs_dir, key, job, code) for key, job in jobs.items()}
    with StudyLock(out_dir, "sandframe reproduce"):  # a second one into this folder is refused
        results = {key: r for key in jobs if (r := load_run(files[key])) is not None}
        todo = {key: job for key, job in jobs.items() if key not in results}
        if progress:
            print(f"reproduce: {len(jobs)} runs, {len(results)} kept from before in {runs_dir}, "
                  f"{len(todo)} to run", file=sys.stderr)  # fmt: skip
        prog = Progress(len(jobs), len(results), progress, what="reproduce", unit="runs")

        def on_result(key, res):
            save_run(files[key], res)  # kept as it comes: Ctrl-C or a killed driver loses no finished run
            results[key] = res
            prog.update(
                [{"key": key, "status": res["status"], "message": res.get("message", ""), "point": {}}]
            )

        if todo:
            try:
                execute(todo, on_result, fmus=build_fmus_bytes(True, True), **where)
            except KeyboardInterrupt:
                done = sum(1 for k in jobs if k in results and results[k]["status"] == "ok")
                print(f"reproduce: interrupted; {done} of {len(jobs)} runs kept in {runs_dir}: the same "
                      "command goes on from them", file=sys.stderr)  # fmt: skip
                raise
    per_seed, per_seed_steady = [], []
    for seed in seed_list:
        runs = {"bedrock": _member_runs(results, "bedrock")}
        runs.update({p: _member_runs(results, f"{p}-seed{seed}") for p in PRESETS})
        per_seed.append(trend_rows(runs, duration))
        per_seed_steady.append(trend_rows(runs, duration, steady_from))
    rows = _seeded_rows(per_seed, "") + _seeded_rows(per_seed_steady, f" [steady, from {steady_from:.3g} s]")
    density = {
        p: _density_of([(results[f"{p}-seed{s}"].get("info") or {}).get("deposit") for s in seed_list])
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
        "confidence": "95 % CI of the mean over seeds, Student t (master/stats.py)",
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


def write_seed_table(out: dict, out_dir: Path) -> None:
    """reproduce-seeds.json and .md in ``out_dir``."""
    out_dir = Path(out_dir)
    text = json.dumps(out, indent=2, default=_plain)
    atomic_write(out_dir / "reproduce-seeds.json", lambda tmp: tmp.write_text(text), make_parents=True)
    table = seeds_table(out)
    atomic_write(out_dir / "reproduce-seeds.md", lambda tmp: tmp.write_text(table))


def _plain(obj):
    """numpy values as JSON: an array as its list, a scalar as its float."""
    return obj.tolist() if hasattr(obj, "tolist") else float(obj)


def read_seed_table(where: Path) -> dict:
    """A seeded table from its folder (reproduce-seeds.json in it) or from the JSON file."""
    f = Path(where) / "reproduce-seeds.json" if Path(where).is_dir() else Path(where)
    try:
        out = json.loads(f.read_text())
    except (OSError, ValueError) as e:
        raise ConfigError(f"reproduce --merge: cannot read a seeded table from {str(where)!r}: {e}") from None
    if not isinstance(out, dict) or "rows" not in out or "seeds" not in out:
        raise ConfigError(f"reproduce --merge: {str(f)!r} is not a table of reproduce --seeds")
    return out


# what must agree for two seeded tables to be parts of one
MERGE_SAME = ("quick", "duration_s", "deposit", "steady_from_s")


def merge_seed_tables(parts: list[dict]) -> dict:
    """One seeded table from tables over disjoint seeds of the same runs (reproduce_seeds with
    first_seed): every row's per-seed values joined, its mean, CI and verdict recomputed.

    Refused (ConfigError, naming the field) when the parts differ in what was run - duration,
    steady window, deposit (grain count, material) - or share a seed. A table written before
    seed_list was recorded holds the seeds 1 .. seeds."""
    if len(parts) < 2:
        raise ConfigError(f"reproduce --merge: {len(parts)} table(s) given, expected at least 2")
    seed_lists = [list(p.get("seed_list") or range(1, int(p["seeds"]) + 1)) for p in parts]
    for i, p in enumerate(parts[1:], start=1):
        for k in MERGE_SAME:
            if p.get(k) != parts[0].get(k):
                raise ConfigError(
                    f"reproduce --merge: table {i + 1} has {k} = {p.get(k)!r}, table 1 {parts[0].get(k)!r}: "
                    "only parts of the same runs over other seeds can be joined"
                )
        if [r["trend"] for r in p["rows"]] != [r["trend"] for r in parts[0]["rows"]]:
            raise ConfigError(f"reproduce --merge: table {i + 1} has other rows than table 1")
    codes = [p.get("code_version") for p in parts]
    known = {c for c in codes if c}
    if len(known) > 1:
        raise ConfigError(
            f"reproduce --merge: the tables ran other code (code versions {', '.join(map(str, codes))}): "
            "samples of two models are not one sample; rerun the older part"
        )
    for i, c in enumerate(codes):
        if not c:
            warn(f"reproduce --merge: table {i + 1} does not record the code it ran (written before "
                 "tables did): joined on trust that its model is the others'")  # fmt: skip
    machines = [p.get("machine") for p in parts]
    if len({json.dumps(m, sort_keys=True) for m in machines if m}) > 1:
        warn("reproduce --merge: the tables were made on other machines (their 'machine' entries): "
             "valid samples of one model, but the same seed gives another deposit there")  # fmt: skip
    joined = sorted(s for sl in seed_lists for s in sl)
    if len(set(joined)) != len(joined):
        twice = sorted({s for s in joined if joined.count(s) > 1})
        raise ConfigError(f"reproduce --merge: seeds {twice} are in more than one table; each seed once")
    rows = []
    for k, row in enumerate(parts[0]["rows"]):
        values = [v for p in parts for v in p["rows"][k]["values"]]
        s = mean_ci(values)
        ref = row["reference"]
        resolved = s["ci_low"] is not None and (s["ci_low"] > ref or s["ci_high"] < ref)
        rows.append({"trend": row["trend"], "paper": row["paper"], "reference": ref, **s,
                     "resolved": bool(resolved), "values": values})  # fmt: skip
    density = {}
    for preset, d in (parts[0].get("preset_density") or {}).items():
        density[preset] = {}
        for key in d:
            values = [v for p in parts for v in p["preset_density"][preset][key]["values"]]
            density[preset][key] = {**mean_ci(values), "values": values}
    # each seed's values in the order of its parts' seed lists, so seed_list matches them
    return {**parts[0], "seeds": len(joined), "seed_list": [s for sl in seed_lists for s in sl],
            "code_version": next(iter(known), None), "machine": machines,
            "rows": rows, "preset_density": density, "merged_from": seed_lists}  # fmt: skip


DENSITY_KEYS = ("packing_fraction", "void_ratio", "coordination_number")


def _density_of(deposits: list) -> dict:
    """Mean +- 95 % CI over seeds of the presets' measured bulk state (soil_fmu.measure)."""
    found = [d for d in deposits if d]
    out = {}
    for k in DENSITY_KEYS:
        values = [float(d[k]) for d in found if d.get(k) is not None]
        out[k] = {**mean_ci(values), "values": values}
    return out


def density_line(density: dict) -> str:
    """'dense: phi 0.841 +- 0.002 (e 0.189), ...' for the tables (a single run: no interval)."""

    def show(s):
        if s.get("mean") is None:
            return "n/a"
        return f"{s['mean']:.3f}" + (f" +- {s['half_width']:.3f}" if s.get("half_width") is not None else "")

    return "; ".join(
        f"{p}: packing fraction {show(d['packing_fraction'])}, void ratio {show(d['void_ratio'])}, "
        f"coordination {show(d['coordination_number'])}"
        for p, d in density.items()
    )


def _seeded_rows(per_seed: list[dict], suffix: str) -> list[dict]:
    """Mean +- CI over seeds of each trend row, and whether its sign is resolved."""
    rows = []
    for text, key, sub, ref, paper in SEEDED_ROWS:
        for part in sub or [None]:
            values = [r[key][part] if part else r[key] for r in per_seed]
            s = mean_ci(values)
            resolved = s["ci_low"] is not None and (s["ci_low"] > ref or s["ci_high"] < ref)
            rows.append({"trend": text.format(p=part) + suffix, "paper": paper, "reference": ref, **s,
                         "resolved": bool(resolved), "values": values})  # fmt: skip
    col = np.array(
        [[r["column_tip_peak_displacement_vs_ah_m"][f"{a:.1f}"] for a in COLUMN_RATIOS] for r in per_seed]
    )
    for i in range(len(COLUMN_RATIOS) - 1):
        s = mean_ci(col[:, i + 1] - col[:, i])
        # resolved either way, as every other row: a CI below 0 is a resolved shrink (the table
        # says "yes (< 0)"), not "CI contains 0"
        resolved = s["ci_low"] is not None and (s["ci_low"] > 0 or s["ci_high"] < 0)
        step = f"{COLUMN_RATIOS[i]:.1f} -> {COLUMN_RATIOS[i + 1]:.1f}"
        rows.append({"trend": f"column tip peak disp. change, a/h {step} [m] (dense){suffix}",
                     "paper": "grows", "reference": 0.0, **s, "resolved": bool(resolved),
                     "values": list(col[:, i + 1] - col[:, i])})  # fmt: skip
    return rows


def seeds_table(out: dict) -> str:
    """The seeded trend table (mean +- 95 % CI, sign resolved) as Markdown."""
    n = out["seeds"]
    lines = [
        f"| trend (MODEL.md) | paper | ours: mean +- 95 % CI over {n} seeds | sign resolved |",
        "|---|---|---|---|",
    ]
    for r in out["rows"]:
        if r["mean"] is None:
            ours = "(no sample)"
        elif r["half_width"] is None:
            ours = f"{r['mean']:.4g} (n = {r['n']}, no interval)"
        else:
            ours = f"{r['mean']:.4g} +- {r['half_width']:.2g}"
        side = ">" if r["mean"] is not None and r["mean"] > r["reference"] else "<"
        verdict = (
            f"yes ({side} {r['reference']:g})"
            if r["resolved"]
            else "no (CI contains {:g})".format(r["reference"])
        )
        lines.append(f"| {r['trend']} | {r['paper']} | {ours} | {verdict} |")
    d = out.get("deposit") or {}
    if d.get("stiffness_reference_radius_m"):
        lines.append("")
        lines.append(
            f"Deposit: {d['n_grains']} grains of the paper's sand (k_n, k_s x r / "
            f"{d['stiffness_reference_radius_m'] * 1e3:.3f} mm, the paper's grain count's mean radius)."
        )
    if out.get("preset_density"):
        lines.append("")
        lines.append(f"The presets' measured bulk state (mean +- 95 % CI over {n} seeds): "
                     + density_line(out["preset_density"]) + ".")  # fmt: skip
    made = out.get("machine")
    made = [m for m in (made if isinstance(made, list) else [made]) if isinstance(m, dict)]
    if made:  # tables written before they recorded it say nothing here
        where = sorted({f"{m['cpu']} (numba {m['numba']}, numpy {m['numpy']})" for m in made})
        lines.append("")
        lines.append(f"Made on {'; '.join(where)}; seeds {out.get('seed_list')}, code "
                     f"{out.get('code_version')} (the same seed settles the same deposit on one kind of "
                     "machine).")  # fmt: skip
    bo = out["bedrock_only"]
    lines.append("")
    lines.append(
        "Bedrock-driven (no soil, no packing sample, one run): frame damaged vs intact, peak top disp. "
        f"{bo['frame_damaged_vs_intact_bedrock_pct']:+.2f} % (paper +34.73 %), peak top acc. "
        f"{bo['frame_acc_damaged_vs_intact_bedrock_pct']:+.2f} % (paper +28.25 %)."
    )
    return "\n".join(lines) + "\n"


def _cells(rows) -> list[tuple[str, str, callable]]:
    """(trend, paper, how one set of rows shows it)."""

    def pct_of(key):
        return lambda r: f"{r[key]:+.2f} %"

    return [
        ("motion amplifies bedrock -> surface (peak acc. ratio; dense / medium / loose)", "> 1",
         lambda r: " / ".join(f"{r['amplification_peak_surface_over_bedrock'][p]:.2f}" for p in PRESETS)),
        ("Fourier ratio surface/bedrock at 20 Hz (dense / medium / loose)", "> 1",
         lambda r: " / ".join(f"{r['amplification_fourier_at_20hz'][p]:.2f}" for p in PRESETS)),
        ("column tip displacement grows with a/h (0 .. 0.8, dense)", "yes",
         lambda r: ("yes" if r["column_displacement_grows_with_ah"] else "no") + ": "
         + ", ".join(f"{v * 1e6:.2f}" for v in r["column_tip_peak_displacement_vs_ah_m"].values()) + " um"),
        ("frame damaged vs intact, peak top disp., bedrock signal",
         f"+{PAPER['frame_damaged_vs_intact_bedrock_pct']} %", pct_of("frame_damaged_vs_intact_bedrock_pct")),
        ("frame damaged vs intact, peak top acc., bedrock signal",
         f"+{PAPER['frame_acc_damaged_vs_intact_bedrock_pct']} %",
         pct_of("frame_acc_damaged_vs_intact_bedrock_pct")),
        ("frame damaged vs intact, peak top disp., surface signal",
         f"+{PAPER['frame_damaged_vs_intact_surface_pct']} %", pct_of("frame_damaged_vs_intact_surface_pct")),
        ("damaged frame: surface-driven vs bedrock-driven peak disp.", "larger",
         pct_of("surface_vs_bedrock_signal_damaged_frame_pct")),
        ("dense vs loose, damaged frame peak disp.", f"+{PAPER['dense_vs_loose_pct']} %",
         pct_of("dense_vs_loose_pct")),
    ]  # fmt: skip


def table(rows) -> str:
    """The single-run trend table as Markdown."""
    f = rows["frequencies_hz"]
    steady = rows.get("steady")
    head = "| trend (MODEL.md) | paper | ours, whole run |"
    rule = "|---|---|---|"
    if steady is not None:
        head += f" ours, steady window ({rows['steady_from_s']:.3g} s to the end) |"
        rule += "---|"
    lines = [head, rule]
    for text, paper, show in _cells(rows):
        lines.append(
            f"| {text} | {paper} | {show(rows)} |" + (f" {show(steady)} |" if steady is not None else "")
        )
    if "bedrock_start" in rows:
        lines.append("")
        lines.append(f"Bedrock start: {rows['bedrock_start']}; {rows['duration_s']:g} s per run.")
    if rows.get("preset_density"):
        lines.append("")
        lines.append(
            "The presets' measured bulk state (one packing each): "
            + density_line(rows["preset_density"])
            + "."
        )
    if f:
        lines.append("")
        lines.append(
            "Natural frequencies [Hz] next to the 20 Hz excitation: "
            + "; ".join(
                f"{k}: " + ", ".join(f"{x:.1f}" for x in v if x > 0)
                for k, v in f.items()
                if k.startswith("frame") or k == "column_ah0.0"
            )
        )
    return "\n".join(lines) + "\n"
