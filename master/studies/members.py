"""A study's members: parsed from a scene's ``[study]``, keyed, grouped into jobs, and their
outcomes as files (``members/<key>.json`` + ``.npz``).

A *parameter point* is one combination of the axes (the cartesian product of ``grid`` times the
rows of ``zip``); a member is a point and a seed. An existing ``[sweep]`` is a grid axis over its
structure key. Members that differ only in ``[structure]`` share one soil run (a *job*: one
co-simulation drives all their structures from the same surface signal).

A member's key hashes its scene and the code version (the sources its numbers depend on), so
a rerun skips what is finished and redoes what a code change made stale. Time series are
compressed ``.npz`` per member: numpy reads them without another dependency, and a file per
member is written whole or not at all, which one shared HDF5/netCDF store cannot promise when
its writer is killed.
"""

import copy
import dataclasses
import hashlib
import importlib.util
import itertools
import json
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from master.analysis.column import resonance_summary, ring_down_summary
from master.analysis.signals import peak, rms
from master.analysis.site import depth_profile
from master.cosim.scene import SCHEMA, SceneError, check_params, core_tables, plan_from_dict
from sandframe_common.atomic import atomic_write
from sandframe_common.broadband import BROADBAND_KINDS
from sandframe_common.errors import ConfigError, warn
from sandframe_common.params import did_you_mean

AXIS_SECTIONS = ("soil", "bedrock", "bedrock_x", "structure", "run")
FINISHED = ("ok", "failed")  # outcomes a rerun keeps; 'lost' and 'interrupted' run again
MAX_MEMBERS = 100_000
CODE_PACKAGES = ("sandframe_common", "soil_fmu", "frame_fmu")
# The sources a member's numbers depend on: the cores, the co-simulation, the analysis that
# makes its metrics and the summary (master.output.rundir) its outcome comes from.
CODE_MODULES = ("master.cosim", "master.analysis", "master.output.rundir", "master.studies.members")


@dataclass(frozen=True)
class Member:
    """One member of a study: its key, parameter point, packing seed and own scene."""

    key: str
    point: dict  # axis -> value
    seed: int | None  # None: a scene without soil has no packing sample
    data: dict  # the member's own scene (no [study], no [sweep])

    def label(self) -> str:
        """The member's point as 'axis=value, ...' (or '(base scene)')."""
        return ", ".join(f"{k}={v}" for k, v in self.point.items()) or "(base scene)"


@dataclass
class Study:
    """A parsed study: its axes, seeds, parameter points and members."""

    name: str
    base_dir: Path | None
    axes: list[str]
    seeds: list[int | None]
    points: list[dict]
    members: list[Member] = field(default_factory=list)
    code_version: str = ""  # the code the members' keys name (code_version() when it was parsed)

    def jobs(self, members: list[Member] | None = None) -> dict[str, dict]:
        """Members grouped by everything but [structure]: job key -> job (one soil run each)."""
        groups: dict[str, dict] = {}
        for m in self.members if members is None else members:
            shared = {k: v for k, v in m.data.items() if k != "structure"}
            gkey = key_hash(shared)
            job = groups.setdefault(
                gkey,
                {
                    "name": self.name,
                    "data": shared,
                    "variants": {},
                    "base_dir": None if self.base_dir is None else str(self.base_dir),
                },
            )
            if "structure" in m.data:
                job["variants"][m.key] = m.data["structure"]
            else:
                job["members_without_structure"] = [*job.get("members_without_structure", []), m.key]
        return groups


def key_hash(obj) -> str:
    """A short stable hash of a JSON-able object (member and job keys)."""
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:16]


def input_hashes(scene: dict) -> dict[str, str]:
    """sha256 of each input file a member's scene reads (its bedrock record), by path."""
    out = {}
    rec = scene.get("bedrock", {}).get("record_file")
    if rec:
        try:
            out[rec] = hashlib.sha256(Path(rec).read_bytes()).hexdigest()
        except OSError:
            out[rec] = "unreadable"  # the member's own validation names the file
    return out


def code_version() -> str:
    """Hash of the sources that decide a member's numbers (:data:`CODE_PACKAGES`, :data:`CODE_MODULES`)."""
    h = hashlib.sha256()
    files = []
    for name in CODE_PACKAGES + CODE_MODULES:
        spec = importlib.util.find_spec(name)
        origin = Path(spec.origin)
        files += sorted(origin.parent.glob("*.py")) if spec.submodule_search_locations else [origin]
    for f in files:
        h.update(f"{f.parent.name}/{f.name}".encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _axis_table(section: str):
    if section in ("soil", "structure"):
        soil, frame = core_tables()
        return [p.name for p in (soil if section == "soil" else frame)]
    return [k for k in SCHEMA[section] if k != "start_from"]


def _check_axes(kind: str, table, used: set) -> dict:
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
            hint = did_you_mean(key, names, f"'{section}.{{}}'")
            raise SceneError(f"study.{kind}: {name!r} is not a known key{hint}")
        if name == "soil.seed":
            raise SceneError(
                f"study.{kind}: 'soil.seed' is not an axis: use study.seeds = N for packing samples"
            )
        if name in used:
            raise SceneError(f"study.{kind}: axis {name!r} is given twice (grid, zip or [sweep])")
        if not isinstance(values, list) or not values:
            raise SceneError(f"study.{kind}.{name!r} = {values!r} is not allowed: expected a non-empty list")
        same = _same_values(section, key, values) if kind == "grid" else None  # zip: by row, below
        if same:
            raise SceneError(
                f"study.{kind}.{name!r} lists {same[0]!r} and {same[1]!r}: they are the same value (one "
                "structure, one deposit) and would run as two members; give each value once"
            )
        used.add(name)
        axes[name] = values
    return axes


def _canonical(section: str, key: str, value) -> str | None:
    """``value`` as the FMU takes it, as text ("0.6", 0.6 and "0.60" for a list of reals are one),
    or None where the check refuses it (left to the member's own check)."""
    try:
        if section in ("soil", "structure"):
            soil, frame = core_tables()
            canon = check_params(section, soil if section == "soil" else frame, {key: value})[key]
        else:
            canon = float(value) if isinstance(value, int | float) and not isinstance(value, bool) else value
    except (ConfigError, TypeError, ValueError):
        return None
    return json.dumps(canon, sort_keys=True, default=str)


def _same_values(section: str, key: str, values: list):
    """The first two of ``values`` that are one value as the FMU takes it, or None."""
    seen = {}
    for v in values:
        mark = _canonical(section, key, v)
        if mark is None:
            continue
        if mark in seen:
            return seen[mark], v
        seen[mark] = v
    return None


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
    if zipped:
        rows = {}
        for k, row in enumerate(zip(*zipped.values(), strict=True)):
            marks = []
            for axis, v in zip(zipped, row, strict=True):
                section, _, key = axis.partition(".")
                marks.append(_canonical(section, key, v))
            if None not in marks and tuple(marks) in rows:
                raise SceneError(
                    f"study.zip rows {rows[tuple(marks)] + 1} and {k + 1} are the same point "
                    f"({', '.join(f'{n} = {v!r}' for n, v in zip(zipped, row, strict=True))}): give each once"
                )
            rows.setdefault(tuple(marks), k)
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
    # The size first: a grid of 1e7 points was built in memory (3.7 GB) before this check.
    n_points = math.prod(len(v) for v in grid.values()) * (len(next(iter(zipped.values()))) if zipped else 1)
    if n_points * len(seeds) > MAX_MEMBERS:
        raise SceneError(
            f"the study has {n_points} points x {len(seeds)} seeds = {n_points * len(seeds)} members: "
            f"more than {MAX_MEMBERS}; split it"
        )
    rows = list(itertools.product(*grid.values())) if grid else [()]
    zrows = list(zip(*zipped.values(), strict=True)) if zipped else [()]
    axes = list(grid) + list(zipped)
    points = [dict(zip(axes, g + z, strict=True)) for g in rows for z in zrows]
    if len(points) * len(seeds) > MAX_MEMBERS:
        raise SceneError(
            f"the study has {len(points)} points x {len(seeds)} seeds = {len(points) * len(seeds)} members: "
            f"more than {MAX_MEMBERS}; split it"
        )
    version = code_version()
    study = Study(name=name, base_dir=base_dir, axes=axes, seeds=seeds, points=points, code_version=version)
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
            # The key names what the numbers come from: the scene, the code, and the content of
            # the input files (a record edited in place left the old members 'current').
            key = key_hash({"scene": m, "code": version, "inputs": input_hashes(m)})
            if key in keys:
                raise SceneError(f"study point {Member('', point, seed, {}).label()} is given twice")
            keys.add(key)
            study.members.append(Member(key=key, point=point, seed=seed, data=m))
    return study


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
        chosen = set(plan.signals)
        with_all = dataclasses.replace(plan, variants=dict(variants))
        signals = tuple(
            s
            for s in with_all.available_signals()
            if s.split("/", 1)[-1] in chosen or plan.signals_are_default
        )
        plan = plan.with_changes(variants=dict(variants), signals=signals)
    if plan.soil is not None and "threads" not in plan.soil:
        # A study's workers fill the cores one process each: automatic threads would only try
        # a second thread to find it taken. Threads 0, 1 and 2 give the same bits.
        plan = plan.with_changes(soil={**plan.soil, "threads": 1})
    return plan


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


def member_metrics(signals: dict, time_s=None, geometry: dict | None = None, broadband: bool = False,
                   rest_from_s: float | None = None, horizontal: dict | None = None,
                   step_s: float = 1e-3) -> dict:  # fmt: skip
    """The summary numbers a study compares (units in the names); with probes (``geometry``:
    the run's info: probe heights) also the depth profile's peak accelerations and layer
    strains; with the run's measured deposit (``geometry['deposit']``) its packing fraction,
    void ratio, coordination and K0; with a broadband base motion (``broadband``: white noise or
    a sweep, so that H1 means something across the band) f1, its half-power damping and
    v_p = 4 H f1 (H: the settled height). When the broadband signal stops before the run ends
    (``rest_from_s``: the base at rest from then on), H1 is read over the signal and f1's damping
    from the ring-down after it (master.analysis.column.free_decay_damping). ``horizontal``
    (the member's [bedrock_x]): its peak surface and base accelerations and, for a harmonic with
    probes, each interval's loop (bottom up, k = 1..: shear strain amplitude, secant shear modulus,
    damping ratio, mean effective stress; master.analysis.cyclic)."""

    def peak_of(s):
        return peak(signals[s]) if s in signals else None

    def rms_of(s):
        return rms(signals[s]) if s in signals else None

    out = {}
    if "surface_displacement" in signals and "bedrock_displacement" in signals:
        # How far the surface sank towards the base over the run (compaction; a small-strain
        # test whose deposit settles this much measured a collapse, not a column) [m]
        rel = np.asarray(signals["bedrock_displacement"]) - np.asarray(signals["surface_displacement"])
        out["surface_settlement_m"] = float(rel[-1] - rel[0]) if len(rel) else None
    if "surface_acceleration" in signals:
        out["surface_peak_acceleration_m_s2"] = peak_of("surface_acceleration")
        out["surface_rms_acceleration_m_s2"] = rms_of("surface_acceleration")
        pb = peak_of("bedrock_acceleration")
        out["amplification_peak"] = out["surface_peak_acceleration_m_s2"] / pb if pb else None
    nodes = sorted(
        int(s[4:].split(".")[0]) for s in signals if s.startswith("node") and s.endswith(".acceleration")
    )
    if nodes:
        top = f"node{nodes[-1]}"
        out["top_peak_displacement_m"] = peak_of(f"{top}.displacement")
        out["top_peak_acceleration_m_s2"] = peak_of(f"{top}.acceleration")
        out["top_rms_acceleration_m_s2"] = rms_of(f"{top}.acceleration")
    if "base_reaction_force" in signals:
        out["base_reaction_peak_N"] = peak_of("base_reaction_force")
    if geometry and geometry.get("probe_heights_m") and time_s is not None and len(time_s):
        profile = depth_profile(time_s, signals, geometry)
        for p in (profile or {}).get("points", [])[1:-1]:  # bedrock and surface are above
            out[f"{p['point']}_peak_acceleration_m_s2"] = p["peak_acceleration_m_s2"]
        for layer in (profile or {}).get("layers", []):
            out[f"layer{layer['layer']}_peak_strain"] = layer.get("peak_strain")
    deposit = (geometry or {}).get("deposit") or {}
    for key in ("packing_fraction", "void_ratio", "coordination_number", "mechanical_coordination_number",
                "rattler_fraction", "k0"):  # fmt: skip
        if deposit.get(key) is not None:
            out[f"deposit_{key}"] = float(deposit[key])
    if (
        broadband
        and time_s is not None
        and "surface_acceleration" in signals
        and "bedrock_acceleration" in signals
    ):
        surface, base = signals["surface_acceleration"], signals["bedrock_acceleration"]
        tail = rest_from_s is not None and time_s[0] < rest_from_s < time_s[-1]
        found = (ring_down_summary(time_s, surface, base, rest_from_s) if tail
                 else resonance_summary(time_s, surface, base))  # fmt: skip
        first = (found["resonances"] or [None])[0]
        # f1 even where its own peak bin's coherence dips (Welch leakage at a sharp peak): it
        # lies inside the coherent band, and its frequency is still the column's first mode
        if first is not None:
            out["f1_hz"] = first["frequency_hz"]
            out["f1_damping_ratio_half_power"] = first["damping_ratio_half_power"]
            if tail:
                out["f1_damping_ratio_free_decay"] = found["free_decay"]["damping_ratio"]
            height = (geometry or {}).get("settled_height_m")
            if height:
                out["v_p_4Hf1_m_s"] = 4.0 * float(height) * first["frequency_hz"]
    if horizontal is not None:
        out["surface_peak_acceleration_x_m_s2"] = peak_of("surface_acceleration_x")
        out["base_peak_acceleration_x_m_s2"] = peak_of("base_acceleration_x")
        out["base_slip_peak_m"] = peak_of("base_slip_x")
        pbx = out["base_peak_acceleration_x_m_s2"]
        out["amplification_peak_x"] = out["surface_peak_acceleration_x_m_s2"] / pbx if pbx else None
        if time_s is not None and len(time_s):
            from master.output.rundir import cyclic_loops

            loops = cyclic_loops(np.asarray(time_s), signals, geometry or {}, horizontal, step_s)
            for k, iv in enumerate((loops or {}).get("intervals", []), start=1):
                out[f"interval{k}_shear_strain"] = iv["shear_strain_amplitude"]
                out[f"interval{k}_secant_shear_modulus_pa"] = iv["secant_shear_modulus_pa"]
                out[f"interval{k}_damping_ratio"] = iv["damping_ratio"]
                out[f"interval{k}_mean_effective_stress_pa"] = iv["mean_effective_stress_pa"]
    return {k: (v if v is None or math.isfinite(v) else None) for k, v in out.items()}


def _broadband(scene: dict) -> bool:
    return (scene.get("bedrock") or {}).get("kind") in BROADBAND_KINDS


def _rest_from(scene: dict) -> float | None:
    """When a broadband base motion stops [s of the run] where the scene says it stops before the
    run ends (``signal_duration_s``, zero after it); None otherwise (or after a start_from, whose
    clock this does not follow)."""
    bedrock, run = scene.get("bedrock") or {}, scene.get("run") or {}
    if (
        bedrock.get("kind") not in BROADBAND_KINDS
        or "signal_duration_s" not in bedrock
        or "start_from" in run
    ):
        return None
    return float(bedrock["signal_duration_s"])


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
        "metrics": member_metrics(
            signals,
            res.get("time_s"),
            res.get("info"),
            _broadband(member.data),
            _rest_from(member.data),
            horizontal=member.data.get("bedrock_x"),
            step_s=float((member.data.get("run") or {}).get("step_s", 1e-3)),
        )
        if status == "ok"
        else {},
        "scene": member.data,
    }
    if signals:
        arrays = {"time_s": np.asarray(res["time_s"]), **{k: np.asarray(v) for k, v in signals.items()}}

        def save(p):
            with open(p, "wb") as fh:
                np.savez_compressed(fh, **arrays)

        atomic_write(folder / f"{member.key}.npz", save)
    text = json.dumps(record, indent=1, allow_nan=False, default=str)
    atomic_write(folder / f"{member.key}.json", lambda p: p.write_text(text))
    return record


def read_member(folder: Path, key: str) -> dict | None:
    """A member's record if it is finished and readable; None (with a warning) if damaged."""
    path = folder / f"{key}.json"
    if not path.exists():
        return None
    try:
        rec = json.loads(path.read_text())
        if rec.get("status") == "ok":
            if not (folder / f"{key}.npz").exists():
                raise ConfigError("its time series file is missing")
            series = read_series(folder, key)  # a truncated .npz stayed 'ok' and broke every plot
            if (
                series is None
                or "time_s" not in series
                or any(v.shape != series["time_s"].shape for v in series.values())
            ):
                raise ConfigError(f"its time series file {key}.npz cannot be read whole")
        return rec
    except (OSError, ValueError) as err:
        warn(f"member file {path} is damaged ({err}); the member runs again")
        return None


def read_series(folder: Path, key: str) -> dict[str, np.ndarray] | None:
    """A member's time series from its .npz, or None if missing or damaged."""
    try:
        with np.load(folder / f"{key}.npz") as z:
            return {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile):
        return None
