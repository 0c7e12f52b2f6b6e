"""``sandframe study``: ensembles over packing seeds and parameter studies, run on Dask.

A scene's ``[study]`` section turns one scene into many *members*::

    [study]
    seeds = 8                                   # packing samples: soil.seed, soil.seed + 1, ...
    grid = { "structure.storey_crack_depth_ratios" = ["0.2", "0.6"], "bedrock.amplitude" = [2e-4, 4e-4] }
    zip = { "soil.preset" = ["dense", "loose"], "soil.friction" = [0.5, 0.3] }   # taken together

A *parameter point* is one combination of the axes (the cartesian product of ``grid`` times the
rows of ``zip``); a member is a point and a seed. An existing ``[sweep]`` is a grid axis over its
structure key. Members that differ only in ``[structure]`` share one soil run (one
co-simulation drives all their structures from the same surface signal: the cheap path), and
each distinct deposit is settled once, before the members that use it start.

Members run as normal co-simulations through the FMUs, each inside a Dask worker: by default a
LocalCluster of processes, one per core, one thread each (the soil FMU then runs single
threaded: OpenMP-threaded runs side by side collapse on a small machine); ``scheduler`` any
existing cluster; ``serial`` in this process. The driver builds the FMUs once and sends their
bytes to the workers, so a worker on another machine needs the installed package, not this
checkout, and never builds.

Output folder (one per scene: the same command again continues it):
    members/<key>.json, members/<key>.npz   a member's outcome and its time series, written
                                             atomically when it finishes (json last)
    members.csv                             a row per member: axes, seed, status, wall, metrics
    stats.csv, stats.json                   per point and metric: n, mean, std, 95 % CI of the
                                             mean (Student t, master.stats)
    stats-vs-<axis>.png, surface-ensemble.png
A member's key hashes its parameters and the code version (the physics packages' sources), so
a rerun skips what is finished and redoes what a code change made stale. Time series are
compressed ``.npz`` per member: numpy reads them without another dependency, and a file per
member is written whole or not at all, which one shared HDF5/netCDF store cannot promise when
its writer is killed.
"""

import copy
import csv
import hashlib
import itertools
import json
import math
import os
import sys
import time
import traceback
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .recorder import _atomic_write
from .scene import SCHEMA, SceneError, plan_from_dict

AXIS_SECTIONS = ("soil", "bedrock", "structure", "run")
FINISHED = ("ok", "failed")  # outcomes a rerun keeps; 'lost' and 'interrupted' run again
MAX_MEMBERS = 100_000
CODE_PACKAGES = ("sandframe_common", "soil_fmu", "frame_fmu")
CODE_MASTER = ("cosim.py", "component.py", "scene.py")


# --------------------------------------------------------------------------- the study's members


@dataclass(frozen=True)
class Member:
    key: str
    point: dict  # axis -> value
    seed: int | None  # None: a scene without soil has no packing sample
    data: dict  # the member's own scene (no [study], no [sweep])

    def label(self) -> str:
        return ", ".join(f"{k}={v}" for k, v in self.point.items()) or "(base scene)"


@dataclass
class Study:
    name: str
    base_dir: Path | None
    axes: list[str]
    seeds: list[int | None]
    points: list[dict]
    members: list[Member] = field(default_factory=list)

    def jobs(self, members: list[Member] | None = None) -> dict[str, dict]:
        """Members grouped by everything but [structure]: job key -> job (one soil run each)."""
        groups: dict[str, dict] = {}
        for m in self.members if members is None else members:
            shared = {k: v for k, v in m.data.items() if k != "structure"}
            gkey = _hash(shared)
            job = groups.setdefault(
                gkey,
                {"name": self.name, "data": shared, "variants": {}, "base_dir": _str(self.base_dir)},
            )
            if "structure" in m.data:
                job["variants"][m.key] = m.data["structure"]
            else:
                job["members_without_structure"] = [*job.get("members_without_structure", []), m.key]
        return groups


def _str(p):
    return None if p is None else str(p)


def _hash(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:16]


def code_version() -> str:
    """Hash of the sources that decide a member's numbers (the cores and the co-simulation)."""
    import importlib.util

    h = hashlib.sha256()
    files = []
    for pkg in CODE_PACKAGES:
        files += sorted(Path(importlib.util.find_spec(pkg).origin).parent.glob("*.py"))
    files += [Path(__file__).parent / name for name in CODE_MASTER]
    for f in files:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _axis_table(section: str):
    if section in ("soil", "structure"):
        from .scene import _core_tables

        soil, frame = _core_tables()
        return [p.name for p in (soil if section == "soil" else frame)]
    return [k for k in SCHEMA[section] if k != "start_from"]


def _check_axes(kind: str, table, used: set) -> dict:
    import difflib

    if not isinstance(table, dict) or not table:
        raise SceneError(
            f'study.{kind} = {table!r} is not allowed: expected a table of "section.key" = [values]'
        )
    axes = {}
    for name, values in table.items():
        section, _, key = str(name).partition(".")
        if section not in AXIS_SECTIONS or not key:
            raise SceneError(
                f'study.{kind}: axis {name!r} is not allowed: expected "section.key" with section one of '
                f"{', '.join(AXIS_SECTIONS)}"
            )
        names = _axis_table(section)
        if key not in names:
            near = difflib.get_close_matches(key, names, n=1)
            hint = f" (did you mean '{section}.{near[0]}'?)" if near else ""
            raise SceneError(f"study.{kind}: {name!r} is not a known key{hint}")
        if name == "soil.seed":
            raise SceneError(
                f"study.{kind}: 'soil.seed' is not an axis: use study.seeds = N for packing samples"
            )
        if name in used:
            raise SceneError(f"study.{kind}: axis {name!r} is given twice (grid, zip or [sweep])")
        if not isinstance(values, list) or not values:
            raise SceneError(f"study.{kind}.{name!r} = {values!r} is not allowed: expected a non-empty list")
        used.add(name)
        axes[name] = values
    return axes


def parse_study(data: dict, name: str, base_dir: Path | None = None) -> Study:
    """The members of a scene with a [study] section, each validated as a scene of its own."""
    spec = data.get("study")
    if spec is None:
        raise SceneError(
            f"scene {name!r} has no [study] section: add one, e.g. [study] seeds = 4 and "
            'grid = { "structure.storey_crack_depth_ratios" = ["0.2", "0.6"] }'
        )
    if not isinstance(spec, dict):
        raise SceneError(f"[study] is not allowed as {spec!r}: expected a table")
    unknown = set(spec) - {"seeds", "grid", "zip"}
    if unknown:
        raise SceneError(f"study.{sorted(unknown)[0]} is not a known key; allowed: seeds, grid, zip")
    n_seeds = spec.get("seeds", 1)
    if isinstance(n_seeds, bool) or not isinstance(n_seeds, int) or not 1 <= n_seeds <= 10_000:
        raise SceneError(f"study.seeds = {n_seeds!r} is not allowed: expected an integer 1 <= seeds <= 10000")
    base = {k: copy.deepcopy(v) for k, v in data.items() if k not in ("study", "sweep")}
    if "soil" not in base and n_seeds > 1:
        raise SceneError(
            f"study.seeds = {n_seeds} is not allowed for a scene without [soil]: seeds are packing "
            "samples of the deposit; a structure-only run is deterministic"
        )
    used: set = set()
    grid = _check_axes("grid", spec["grid"], used) if "grid" in spec else {}
    zipped = _check_axes("zip", spec["zip"], used) if "zip" in spec else {}
    if zipped and len({len(v) for v in zipped.values()}) > 1:
        lengths = ", ".join(f"{k}: {len(v)}" for k, v in zipped.items())
        raise SceneError(f"study.zip lists are taken together and must be equally long; they are {lengths}")
    if "sweep" in data:  # the cheap path: one more structure axis (shares the soil run)
        sw = data["sweep"]
        if not isinstance(sw, dict) or "key" not in sw or not isinstance(sw.get("values"), list):
            raise SceneError('[sweep] needs key = "..." and values = [...]')
        axis = f"structure.{sw['key']}"
        if axis in used:
            raise SceneError(f"[sweep] varies {axis!r}, which the study already has as an axis")
        if "structure" not in base:
            raise SceneError("[sweep] needs a [structure]: it varies one structure parameter")
        grid[axis] = sw["values"]
    seed0 = int(base.get("soil", {}).get("seed", 1)) if "soil" in base else None
    seeds = [seed0 + i for i in range(n_seeds)] if seed0 is not None else [None]
    rows = list(itertools.product(*grid.values())) if grid else [()]
    zrows = list(zip(*zipped.values(), strict=True)) if zipped else [()]
    axes = list(grid) + list(zipped)
    points = [dict(zip(axes, g + z, strict=True)) for g in rows for z in zrows]
    if len(points) * len(seeds) > MAX_MEMBERS:
        raise SceneError(
            f"the study has {len(points)} points x {len(seeds)} seeds = {len(points) * len(seeds)} members: "
            f"more than {MAX_MEMBERS}; split it"
        )
    study = Study(name=name, base_dir=base_dir, axes=axes, seeds=seeds, points=points)
    version = code_version()
    keys: set = set()
    for point in points:
        for seed in seeds:
            m = copy.deepcopy(base)
            for axis, value in point.items():
                section, _, key = axis.partition(".")
                m.setdefault(section, {})[key] = value
            if seed is not None:
                m["soil"]["seed"] = seed
            rec = m.get("bedrock", {}).get("record_file")
            if rec and base_dir is not None and not Path(rec).is_absolute():
                m["bedrock"]["record_file"] = str((Path(base_dir) / rec).resolve())  # the key names the file
            try:
                plan_from_dict(m, name=name, base_dir=base_dir)
            except SceneError as err:
                where = f"study point {Member('', point, seed, {}).label()}" + (
                    f", seed {seed}" if seed is not None else ""
                )
                raise SceneError(f"{where}: {err}") from None
            key = _hash({"scene": m, "code": version})
            if key in keys:
                raise SceneError(f"study point {Member('', point, seed, {}).label()} is given twice")
            keys.add(key)
            study.members.append(Member(key=key, point=point, seed=seed, data=m))
    return study


# --------------------------------------------------------------------------- what runs in a worker


def _fmu_files(fmus: dict[str, bytes]) -> dict[str, str]:
    """The driver's FMUs as files in this machine's cache (written once, atomically)."""
    from soil_fmu.packing import cache_dir

    out = {}
    for model, blob in fmus.items():
        folder = cache_dir() / "fmus" / hashlib.sha256(blob).hexdigest()[:16]
        path = folder / f"{model}.fmu"
        if not path.exists():
            folder.mkdir(parents=True, exist_ok=True)
            tmp = folder / f".{model}.{os.getpid()}.tmp"
            tmp.write_bytes(blob)
            os.replace(tmp, path)
        out[model] = str(path)
    return out


def job_plan(job: dict):
    """The co-simulation plan of one job: its soil, bedrock and run, and all its structures."""
    data = dict(job["data"])
    variants = job.get("variants") or {}
    if variants:
        data["structure"] = next(iter(variants.values()))
    plan = plan_from_dict(
        data, name=job["name"], base_dir=None if job["base_dir"] is None else Path(job["base_dir"])
    )
    if variants:
        plan.variants = dict(variants)
        chosen = set(plan.signals)
        plan.signals = tuple(
            s for s in plan.available_signals() if s.split("/", 1)[-1] in chosen or plan.signals_are_default
        )
    return plan


def settle_deposit(job: dict, fmus: dict[str, bytes]) -> str:
    """Settle (or find in the cache) the deposit of a job's soil, through the soil FMU."""
    from .component import Component

    try:
        plan = job_plan(job)
        if plan.soil is None:
            return "no soil"
        path = _fmu_files({"SoilDeposit": fmus["SoilDeposit"]})["SoilDeposit"]
        with Component(Path(path), "soil", plan.soil_parameters()):
            pass
        return "settled"
    except Exception as err:  # noqa: BLE001 - the job reports it with the member
        return f"settling failed: {err}"


def _fmus_task(fmus: dict[str, bytes]) -> dict[str, bytes]:
    return fmus


def run_job(job: dict, fmus: dict[str, bytes], _settled=None) -> dict:
    """One co-simulation (a soil run and its structures). Never raises: a failure is an outcome."""
    from .cosim import run_cosim
    from .recorder import summary

    t0, started, cpu0 = time.perf_counter(), time.time(), time.process_time()
    try:
        plan = job_plan(job)
        result = run_cosim(plan, progress=False, fmus=_fmu_files(fmus))
        info = summary(result)
        ok = bool(info["complete"])
        return {
            "status": "ok" if ok else ("interrupted" if result.interrupted else "failed"),
            "message": "" if ok else info["message"],
            "time_s": result.time_s,
            "signals": result.signals,
            "info": {
                k: info.get(k)
                for k in (
                    "n_grains",
                    "dem_dt_s",
                    "settled_height_m",
                    "startup_wall_s",
                    "stepping_wall_s",
                    "probe_heights_m",
                    "surface_band_height_m",
                )  # fmt: skip
                if k in info
            },
            "wall_s": time.perf_counter() - t0,
            "worker_pid": os.getpid(),
            "started_unix_s": started,
            "ended_unix_s": time.time(),
            "cpu_s": time.process_time() - cpu0,  # below wall_s: the worker waited for a core
        }
    except Exception as err:  # noqa: BLE001 - recorded with the member, the study goes on
        last = traceback.format_exception_only(type(err), err)[-1].strip()
        return {
            "status": "failed",
            "message": last,
            "wall_s": time.perf_counter() - t0,
            "worker_pid": os.getpid(),
        }


def split_job_result(job: dict, res: dict) -> dict[str, dict]:
    """Member key -> that member's outcome: the shared soil signals plus its own structure's."""
    keys = list(job.get("variants") or {}) + list(job.get("members_without_structure", []))
    out = {}
    for key in keys:
        r = {k: v for k, v in res.items() if k not in ("signals",)}
        if "signals" in res:
            sig = {}
            for name, values in res["signals"].items():
                label, sep, rest = name.partition("/")
                if not sep:
                    sig[name] = values
                elif label == key:
                    sig[rest] = values
            r["signals"] = sig
        out[key] = r
    return out


# --------------------------------------------------------------------------- metrics and files


def member_metrics(signals: dict, time_s=None, geometry: dict | None = None) -> dict:
    """The summary numbers a study compares (units in the names); with probes (``geometry``:
    the run's probe heights) also the depth profile's peak accelerations and layer strains."""

    def peak(s):
        return float(np.max(np.abs(signals[s]))) if s in signals and len(signals[s]) else None

    def rms(s):
        return float(np.sqrt(np.mean(np.square(signals[s])))) if s in signals and len(signals[s]) else None

    out = {}
    if "surface_acceleration" in signals:
        out["surface_peak_acceleration_m_s2"] = peak("surface_acceleration")
        out["surface_rms_acceleration_m_s2"] = rms("surface_acceleration")
        pb = peak("bedrock_acceleration")
        out["amplification_peak"] = out["surface_peak_acceleration_m_s2"] / pb if pb else None
    nodes = sorted(
        int(s[4:].split(".")[0]) for s in signals if s.startswith("node") and s.endswith(".acceleration")
    )
    if nodes:
        top = f"node{nodes[-1]}"
        out["top_peak_displacement_m"] = peak(f"{top}.displacement")
        out["top_peak_acceleration_m_s2"] = peak(f"{top}.acceleration")
        out["top_rms_acceleration_m_s2"] = rms(f"{top}.acceleration")
    if "base_reaction_force" in signals:
        out["base_reaction_peak_N"] = peak("base_reaction_force")
    if geometry and geometry.get("probe_heights_m") and time_s is not None and len(time_s):
        from .site import depth_profile

        profile = depth_profile(time_s, signals, geometry)
        for p in (profile or {}).get("points", [])[1:-1]:  # bedrock and surface are above
            out[f"{p['point']}_peak_acceleration_m_s2"] = p["peak_acceleration_m_s2"]
        for layer in (profile or {}).get("layers", []):
            out[f"layer{layer['layer']}_peak_strain"] = layer.get("peak_strain")
    return {k: (v if v is None or math.isfinite(v) else None) for k, v in out.items()}


def write_member(folder: Path, member: Member, res: dict) -> dict:
    """The member's series (npz) then its outcome (json, last: its presence means finished)."""
    signals = res.get("signals") or {}
    status, message = res["status"], " ".join(str(res.get("message", "")).split())  # one line
    bad = [s for s, v in signals.items() if not np.isfinite(v).all()]
    if status == "ok" and bad:  # never "ok" with a NaN in it
        status, message = "failed", f"signal {bad[0]} has non-finite values"
    record = {
        "key": member.key,
        "point": member.point,
        "seed": member.seed,
        "status": status,
        "message": message,
        "wall_s": res.get("wall_s"),
        "cpu_s": res.get("cpu_s"),
        "worker_pid": res.get("worker_pid"),
        "timing_unix_s": {k: res.get(f"{k}_unix_s") for k in ("started", "ended", "received")},
        "info": res.get("info", {}),
        "metrics": member_metrics(signals, res.get("time_s"), res.get("info")) if status == "ok" else {},
        "scene": member.data,
    }
    if signals:
        arrays = {"time_s": np.asarray(res["time_s"]), **{k: np.asarray(v) for k, v in signals.items()}}

        def save(p):
            with open(p, "wb") as fh:
                np.savez_compressed(fh, **arrays)

        _atomic_write(folder / f"{member.key}.npz", save)
    text = json.dumps(record, indent=1, allow_nan=False, default=str)
    _atomic_write(folder / f"{member.key}.json", lambda p: p.write_text(text))
    return record


def read_member(folder: Path, key: str) -> dict | None:
    """A member's record if it is finished and readable; None (with a warning) if damaged."""
    path = folder / f"{key}.json"
    if not path.exists():
        return None
    try:
        rec = json.loads(path.read_text())
        if rec.get("status") == "ok" and not (folder / f"{key}.npz").exists():
            raise ValueError("its time series file is missing")
        return rec
    except (OSError, ValueError) as err:
        print(
            f"sandframe: warning: member file {path} is damaged ({err}); the member runs again",
            file=sys.stderr,
        )
        return None


def read_series(folder: Path, key: str) -> dict[str, np.ndarray] | None:
    try:
        with np.load(folder / f"{key}.npz") as z:
            return {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError):
        return None


# --------------------------------------------------------------------------- running the members


class Progress:
    """Members done / total with failures and an ETA, one line per finished job."""

    def __init__(self, total: int, done: int, enabled: bool, what: str = "study", unit: str = "members"):
        self.total, self.done, self.failed, self.enabled = total, done, 0, enabled
        self.start, self.done0 = time.perf_counter(), done
        self.what, self.unit = what, unit

    def update(self, records: list[dict]) -> None:
        for rec in records:
            self.done += 1
            if rec["status"] != "ok":
                self.failed += 1
                print(f"sandframe: {self.unit[:-1]} {rec['key']} ({_label(rec)}) {rec['status']}: "
                      f"{rec['message']}", file=sys.stderr)  # fmt: skip
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.start
        new = self.done - self.done0
        eta = elapsed / new * (self.total - self.done) if new else float("nan")
        eta_text = f", ETA {eta:.0f} s" if math.isfinite(eta) and self.done < self.total else ""
        print(f"{self.what}: {self.done}/{self.total} {self.unit} ({self.failed} not ok), {elapsed:.0f} s"
              f"{eta_text}", file=sys.stderr, flush=True)  # fmt: skip


def _label(rec: dict) -> str:
    m = Member(rec["key"], rec.get("point") or {}, rec.get("seed"), {})
    return m.label() + (f", seed {m.seed}" if m.seed is not None else "")


def build_fmus_bytes(needs_soil: bool, needs_frame: bool) -> dict[str, bytes]:
    from .build import FRAME, SOIL, ensure_fmu

    out = {}
    if needs_soil:
        out["SoilDeposit"] = ensure_fmu(SOIL).read_bytes()
    if needs_frame:
        out["CrackedFrame"] = ensure_fmu(FRAME).read_bytes()
    return out


def local_cluster(workers: int | None):
    """Processes, one thread each; a worker that dies takes its task with it once, not twice."""
    import dask
    from distributed import LocalCluster

    n = workers or os.cpu_count() or 1
    with dask.config.set({"distributed.scheduler.allowed-failures": 1, "distributed.worker.daemon": False}):
        return LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                            silence_logs=40)  # fmt: skip


@contextmanager
def _client(workers, scheduler, futures: dict):
    """A Dask client on ``scheduler``, or on a local cluster started (and stopped) here;
    on the way out, whatever is still in ``futures`` is cancelled."""
    from distributed import Client

    cluster = None if scheduler else local_cluster(workers)
    client = Client(scheduler or cluster, set_as_default=False)
    try:
        yield client
    finally:
        for fut in futures:
            fut.cancel()
        client.close()
        if cluster is not None:
            cluster.close()


def execute(jobs: dict[str, dict], on_result, *, workers=None, scheduler=None, serial=False,
            fmus: dict[str, bytes]) -> None:  # fmt: skip
    """Run ``jobs`` (job key -> job) and call ``on_result(job_key, result)`` in this process as
    each one finishes. Ctrl-C cancels what is running and raises KeyboardInterrupt."""
    if serial:
        from .cosim import Interrupt, interruptible

        with interruptible(announce=False):
            for jkey, job in jobs.items():
                res = run_job(job, fmus)
                on_result(jkey, res)
                if Interrupt.requested:
                    raise KeyboardInterrupt
        return
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    futures = {}
    with _client(workers, scheduler, futures) as client:
        # The FMUs as a task of their own, not scattered data: scattered data dies with the
        # workers that hold it (seen: one killed worker cancelled every member, "already
        # forgotten"); a task's result the scheduler can compute again on a new worker.
        blobs = client.submit(_fmus_task, fmus, key=f"fmus-{_hash(sorted(fmus))}", pure=False)
        settled = {}
        for jkey, job in jobs.items():
            if "soil" in job["data"]:
                dkey = _hash(job["data"]["soil"])
                if dkey not in settled:
                    settled[dkey] = client.submit(
                        settle_deposit, job, blobs, key=f"settle-{dkey}", pure=False
                    )
                dep = settled[dkey]
            else:
                dep = None
            fut = client.submit(run_job, job, blobs, dep, key=f"member-{jkey}", pure=False, retries=0)
            futures[fut] = jkey
        for fut in as_completed(list(futures), loop=client.loop):
            jkey = futures[fut]
            try:
                res = fut.result()
            except KilledWorker as err:
                res = {"status": "lost", "message": f"its worker died twice ({err})"}
            except Exception as err:  # noqa: BLE001 - run_job never raises: this is the cluster's
                # (a cancelled future, a lost connection, a worker that cannot import sandframe):
                # not an outcome of the member, so 'lost', and the same command runs it again
                res = {
                    "status": "lost",
                    "message": traceback.format_exception_only(type(err), err)[-1].strip(),
                }
            on_result(jkey, res)


def map_tasks(fn, items: dict, on_result, *, workers=None, scheduler=None, serial=False, waves=None) -> None:
    """``on_result(key, fn(item))`` for every item, on Dask (or serially), as each finishes.

    ``waves``: optional list of item-key lists run one after another (e.g. settle deposits
    first); by default one wave. A task that raises is reported as ``{"error": message}``."""
    waves = waves or [list(items)]

    def safe(item):
        try:
            return fn(item)
        except Exception as err:  # noqa: BLE001 - reported with its item
            return {"error": traceback.format_exception_only(type(err), err)[-1].strip()}

    if serial:
        for wave in waves:
            for key in wave:
                on_result(key, safe(items[key]))
        return
    from distributed import as_completed

    futures = {}
    with _client(workers, scheduler, futures) as client:
        for wave in waves:
            futures.clear()
            for k in wave:
                futures[client.submit(safe, items[k], key=f"task-{_hash(k)}-{k}"[:120], pure=False)] = k
            for fut in as_completed(list(futures), loop=client.loop):
                try:
                    res = fut.result()
                except Exception as err:  # noqa: BLE001 - a worker that died twice
                    res = {"error": traceback.format_exception_only(type(err), err)[-1].strip()}
                on_result(futures[fut], res)


# --------------------------------------------------------------------------- the command


def study_dir(out: Path, name: str) -> Path:
    return Path(out) / f"{name}-study"


class StudyBusyError(RuntimeError):
    """Another driver holds the study folder."""


class StudyLock:
    """One driver per study folder: a second one at the same time is refused, not interleaved."""

    def __init__(self, folder: Path):
        self.path = Path(folder) / ".study.lock"

    def __enter__(self):
        import fcntl

        self.fh = open(self.path, "w")  # noqa: SIM115 - held for the study's life
        try:
            fcntl.flock(self.fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self.fh.close()
            raise StudyBusyError(
                f"another `sandframe study` is writing to {self.path.parent}: "
                "wait for it, or use another --out"
            ) from None
        self.fh.write(str(os.getpid()))
        self.fh.flush()
        return self

    def __exit__(self, *exc):
        self.fh.close()


def run_study(study: Study, out_dir: Path, *, workers=None, scheduler=None, serial=False,
              progress=True, retry_failed=False, plots=True) -> dict:  # fmt: skip
    """Run the study's missing members into ``out_dir`` and write its tables; returns stats."""
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ValueError(f"--out: {str(out_dir)!r} is a file; expected a folder")
    folder = out_dir / "members"
    folder.mkdir(parents=True, exist_ok=True)
    with StudyLock(out_dir):
        records = {}
        for m in study.members:
            rec = read_member(folder, m.key)
            if rec is not None and (
                rec["status"] == "ok" or (rec["status"] in FINISHED and not retry_failed)
            ):
                records[m.key] = rec
        todo = [m for m in study.members if m.key not in records]
        by_key = {m.key: m for m in study.members}
        jobs = study.jobs(todo)
        n_jobs = len(jobs)
        where = "serially" if serial else (f"on {scheduler}" if scheduler else "on a local Dask cluster")
        print(
            f"study {study.name}: {len(study.points)} points x {len(study.seeds)} seeds = "
            f"{len(study.members)} members; {len(records)} finished before, {len(todo)} to run as "
            f"{n_jobs} soil runs {where}",
            file=sys.stderr,
        )
        prog = Progress(len(study.members), len(records), progress)
        interrupted = False

        def on_result(jkey, res):
            res = {**res, "received_unix_s": time.time()}
            written = [
                write_member(folder, by_key[k], r) for k, r in split_job_result(jobs[jkey], res).items()
            ]
            for rec in written:
                records[rec["key"]] = rec
            prog.update(written)

        if jobs:
            needs_soil = any("soil" in j["data"] for j in jobs.values())
            needs_frame = any(j["variants"] for j in jobs.values())
            fmus = build_fmus_bytes(needs_soil, needs_frame)
            try:
                execute(jobs, on_result, workers=workers, scheduler=scheduler, serial=serial, fmus=fmus)
            except KeyboardInterrupt:
                interrupted = True
        stats = write_tables(study, out_dir, records, plots=plots)
        stats["interrupted"] = interrupted
        return stats


def write_tables(study: Study, out_dir: Path, records: dict, plots: bool = True) -> dict:
    """members.csv, stats.csv, stats.json (and plots) over the study's finished members."""
    from .stats import mean_ci

    recs = [records[m.key] for m in study.members if m.key in records]
    metrics = sorted({k for r in recs for k in r.get("metrics", {})})
    rows = []
    for m in study.members:
        r = records.get(m.key, {"status": "pending", "message": "", "metrics": {}, "wall_s": None})
        rows.append(
            {"key": m.key, **{a: m.point.get(a) for a in study.axes}, "seed": m.seed, "status": r["status"],
             "wall_s": r.get("wall_s"), **{k: r["metrics"].get(k) for k in metrics}, "message": r["message"]}
        )  # fmt: skip
    header = ["key", *study.axes, "seed", "status", "wall_s", *metrics, "message"]

    def write_csv(path, header, rows):
        def w(p):
            with open(p, "w", newline="") as fh:
                wr = csv.DictWriter(fh, fieldnames=header)
                wr.writeheader()
                wr.writerows([{k: ("" if v is None else v) for k, v in row.items()} for row in rows])

        _atomic_write(path, w)

    write_csv(out_dir / "members.csv", header, rows)
    points = []
    stat_rows = []
    for point in study.points:
        mem = [m for m in study.members if m.point == point]
        ok = [records[m.key] for m in mem if records.get(m.key, {}).get("status") == "ok"]
        per = {k: mean_ci([r["metrics"].get(k) for r in ok]) for k in metrics}
        points.append({"point": point, "members": len(mem), "ok": len(ok), "metrics": per})
        for k, s in per.items():
            stat_rows.append({**point, "metric": k, "n": s["n"], "mean": s["mean"], "std": s["std"],
                              "ci95_low": s["ci_low"], "ci95_high": s["ci_high"]})  # fmt: skip
    write_csv(
        out_dir / "stats.csv", [*study.axes, "metric", "n", "mean", "std", "ci95_low", "ci95_high"], stat_rows
    )
    counts = {
        s: sum(1 for r in rows if r["status"] == s)
        for s in ("ok", "failed", "lost", "interrupted", "pending")
    }
    stats = {
        "study": study.name,
        "axes": study.axes,
        "seeds": study.seeds,
        "members": counts,
        "complete": counts["ok"] == len(rows),
        "confidence": {"level": 0.95, "method": "Student t on the mean (master/stats.py)"},
        "code_version": code_version(),
        "points": points,
    }
    text = json.dumps(stats, indent=2, allow_nan=False, default=str)
    _atomic_write(out_dir / "stats.json", lambda p: p.write_text(text))
    if plots and recs:
        from .plots import plot_study

        plot_study(study, out_dir, records, points, metrics)
    return stats
