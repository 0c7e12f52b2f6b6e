"""Scene files (TOML) -> a validated plan of which FMUs run, with which parameters.

    [run]        duration_s, step_s, order ('gauss-seidel' | 'jacobi'), output_interval_steps,
                 start_from ('RUN_DIR@t'), max_grain_steps (the work a run may take, default 1e12)
    [bedrock]    kind ('displacement' | 'velocity' | 'acceleration' | 'record'), amplitude,
                 frequency_hz, ramp_cycles (0: the paper's impulsive start), record_file (.AT2
                 or two columns), record_scale, record_start_s, record_end_s, record_pad
    [soil]       SoilDeposit parameters (width_m, n_grains, preset, friction, record_probes, ...);
                 absent: no soil FMU, the bedrock motion drives the structure directly
    [structure]  CrackedFrame parameters (structure_kind, storey_crack_depth_ratios, ...);
                 absent: a soil-only site-response run
    [outputs]    signals = [...] (default: all the plan's signals)
    [analysis]   damping (of the response spectra, default 0.05), smoothing_b (Konno-Ohmachi
                 bandwidth of the transfer function; default none), steady_from_s (start of the
                 steady window; default after the ramp and the deposit's first-mode settling)
    [study]      seeds, grid, zip: many members of this scene (master.studies.members)

Unknown keys, wrong types and out-of-range values are refused with the key path,
the value and what is allowed ("did you mean" for near misses), before any FMU is built
or started. Keys and types of [soil] and [structure] come from the FMUs' parameter tables
(soil_fmu.config.PARAMETERS, frame_fmu.config.PARAMETERS); their ranges are checked by the
cores' own configs (``from_parameters``), whose messages are reported with the key path.
"""

import dataclasses
import functools
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from sandframe_common.broadband import DEFAULT_BAND_HZ, RECORD_KINDS
from sandframe_common.errors import ConfigError
from sandframe_common.motion import DEFAULT_AMPLITUDE, DEFAULT_FREQUENCY_HZ
from sandframe_common.params import did_you_mean
from sandframe_common.records import check_coverage

SCENE_DIR = Path(__file__).resolve().parents[1] / "scenes"  # master/scenes, shipped as package data


class SceneError(ConfigError):
    """A scene (file, table, key or value) is not allowed; the message names it and what is."""


def _num(lo=None, hi=None, lo_open=False, integer=False):
    def check(path, v):
        ok_type = isinstance(v, int) if integer else isinstance(v, int | float)
        if isinstance(v, bool) or not ok_type:
            raise SceneError(
                f"{path} = {v!r} is not allowed: expected {'an integer' if integer else 'a number'}"
            )
        if not math.isfinite(v):
            raise SceneError(f"{path} = {v!r} is not allowed: expected a finite number")
        if lo is not None and (v <= lo if lo_open else v < lo):
            raise SceneError(f"{path} = {v!r} is not allowed: expected {'>' if lo_open else '>='} {lo}")
        if hi is not None and v > hi:
            raise SceneError(f"{path} = {v!r} is not allowed: expected <= {hi}")
        return v

    return check


def _choice(*options):
    def check(path, v):
        if v not in options:
            raise SceneError(
                f"{path} = {v!r} is not allowed: expected one of {', '.join(map(repr, options))}"
            )
        return v

    return check


def _boolean(path, v):
    if not isinstance(v, bool):
        raise SceneError(f"{path} = {v!r} is not allowed: expected true or false")
    return v


def _string(path, v):
    if not isinstance(v, str):
        raise SceneError(f"{path} = {v!r} is not allowed: expected a string")
    return v


POS = _num(0.0, lo_open=True)
NONNEG = _num(0.0)
SCHEMA = {
    "run": {
        "duration_s": POS,
        "step_s": POS,
        "order": _choice("gauss-seidel", "jacobi"),
        "output_interval_steps": _num(1, integer=True),
        "start_from": _string,
        "max_grain_steps": _num(1.0),
    },
    "bedrock": {
        "kind": _choice("displacement", "velocity", "acceleration", "record", "white_noise", "sweep"),
        "amplitude": _num(),
        "frequency_hz": POS,
        "ramp_cycles": _num(0, 1000, integer=True),
        "record_file": _string,
        "record_scale": _num(),
        "record_start_s": NONNEG,
        "record_end_s": NONNEG,
        "record_pad": _boolean,
        "band_low_hz": POS,
        "band_high_hz": POS,
        "noise_seed": _num(0, integer=True),
        "signal_duration_s": POS,
    },
    "soil": None,  # from soil_fmu.config.PARAMETERS (see core_tables)
    "structure": None,  # from frame_fmu.config.PARAMETERS
    "sweep": {"key": _string, "values": None},
    "outputs": {"signals": None},
    "analysis": {
        "damping": _num(0.0, 0.999),
        "smoothing_b": _num(0.0, lo_open=True),
        "steady_from_s": NONNEG,
    },
    "study": None,  # read by master.studies.members (`sandframe study`); a plain run runs the base scene
}

# What each key of the master's own tables means (with its unit): the parameter reference of
# the documentation is generated from SCHEMA, this and the FMUs' parameter tables
# (tests/unit/test_scene.py keeps every SCHEMA key described).
KEY_DOCS = {
    "run": {
        "duration_s": "simulated time of the run [s] (a whole number of steps)",
        "step_s": "communication step h between the FMUs [s]",
        "order": "'gauss-seidel' (soil first, the frame sees this step's surface) or 'jacobi'",
        "output_interval_steps": "record every N-th communication step [-]",
        "start_from": "'RUN_DIR@t': start the soil from a checkpoint saved at t [s] of another run",
        "max_grain_steps": "refuse a run estimated above this many grain-steps [-]",
    },
    "bedrock": {
        "kind": "'displacement', 'velocity', 'acceleration' (A sin 2 pi f t of that quantity), "
        "'record', 'white_noise' or 'sweep'",
        "amplitude": "A of the harmonic [m, m/s or m/s2]; white noise: RMS, sweep: peak [m/s2]",
        "frequency_hz": "f of the harmonic [Hz]",
        "ramp_cycles": "raise the amplitude over N cycles, (1 - cos) / 2 (0: the paper's impulsive start)",
        "record_file": "a PEER NGA .AT2 file or two columns (time, acceleration; a units line optional)",
        "record_scale": "multiplies the record's accelerations [-]",
        "record_start_s": "start of the record's window; it becomes t = 0 [s]",
        "record_end_s": "end of the record's window [s]",
        "record_pad": "zero acceleration outside the record instead of refusing a run it does not cover",
        "band_low_hz": "white noise / sweep: lowest frequency [Hz]",
        "band_high_hz": "white noise / sweep: highest frequency [Hz]",
        "noise_seed": "white noise: the generator's seed [-]",
        "signal_duration_s": "white noise / sweep: length of the signal, tapered at both ends [s] "
        "(default: the run)",
    },
    "sweep": {
        "key": "a [structure] parameter to vary: every value drives its own structure from one soil run",
        "values": "the list of values of that parameter",
    },
    "outputs": {"signals": "the signals to record (default: every signal the scene's FMUs produce)"},
    "analysis": {
        "damping": "damping ratio of the response spectra [-]",
        "smoothing_b": "Konno-Ohmachi bandwidth b of the transfer function's smoothing (default: none)",
        "steady_from_s": "start of the steady window [s] (default: after the ramp and the deposit's "
        "first-mode settling, at most half the run)",
    },
}

# Scene keys that the scene sets itself (from [bedrock]), not the user in [soil].
_SOIL_FROM_BEDROCK = (
    "excitation_kind", "amplitude", "frequency_hz", "ramp_cycles", "record_file", "record_scale",
    "record_start_s", "record_end_s", "record_pad", "band_low_hz", "band_high_hz", "noise_seed",
    "signal_duration_s",
)  # fmt: skip
# A broadband kind's amplitude is an acceleration (white noise: RMS, sweep: peak) [m/s2]; these
# defaults stay well below g, so that no grain lifts off (a small-strain test).
BROADBAND_AMPLITUDE_M_S2 = {"white_noise": 0.5, "sweep": 1.0}


def core_tables():
    """The FMUs' parameter tables (imported lazily: the cores load numba)."""
    from frame_fmu.config import PARAMETERS as FRAME_PARAMETERS
    from soil_fmu.config import PARAMETERS as SOIL_PARAMETERS

    soil = tuple(p for p in SOIL_PARAMETERS if p.name not in _SOIL_FROM_BEDROCK)
    return soil, FRAME_PARAMETERS


def _check_params(section: str, table, values: dict) -> dict:
    """Keys and types against a core's table; the values as the FMU takes them."""
    from sandframe_common.errors import ConfigError
    from sandframe_common.params import coerce, format_reals, unknown_key

    if not isinstance(values, dict):
        raise SceneError(f"[{section}] is not allowed as {values!r}: expected a table")
    by_name = {p.name: p for p in table}
    out = {}
    for key, value in values.items():
        if key not in by_name:
            raise SceneError(str(unknown_key(f"{section}.", key, by_name)))
        p = by_name[key]
        try:
            v = coerce(p, value, f"{section}.{key}")
        except ConfigError as err:
            raise SceneError(str(err)) from None
        out[key] = format_reals(v) if p.kind == "reals" else v
    return out


def _validate_with_core(section: str, build, params: dict):
    """Run the core's config over the scene's parameters: its range checks, its message; the
    config it built."""
    try:
        return build(params)
    except ConfigError as err:
        raise SceneError(f"{section}: {err}") from None


MAX_RECORDING_BYTES = 4 * 2**30  # the recording is held in memory: refuse what cannot fit


def _check_work(plan: "Plan", soil_config) -> None:
    """Estimate the work and the memory of a run before any of it is done, and refuse what
    cannot finish or fit, naming the estimate."""
    n_rec = plan.n_steps // plan.output_interval_steps + 1
    n_sig = len(plan.signals) + 1
    if 8.0 * n_rec * n_sig > MAX_RECORDING_BYTES:
        raise SceneError(
            f"run.duration_s = {plan.duration_s:g} is not allowed: recording {n_sig - 1} signals at "
            f"{n_rec:.3g} times needs {8.0 * n_rec * n_sig / 2**30:.3g} GiB; expected at most "
            f"{MAX_RECORDING_BYTES / 2**30:g} GiB (raise run.output_interval_steps or record fewer "
            "[outputs] signals)"
        )
    if soil_config is None:
        return
    dt = soil_config.dem_step_bound_s()
    per_step = max(1, math.ceil(plan.step_s / dt - 1e-9))
    from soil_fmu.config import MAX_DEM_STEPS_PER_STEP

    if per_step > MAX_DEM_STEPS_PER_STEP:
        raise SceneError(
            f"run.step_s = {plan.step_s:g} s is not allowed: with a DEM step of at most {dt:.3g} s it asks "
            f"for {per_step:.3g} DEM steps per communication step; expected at most "
            f"{MAX_DEM_STEPS_PER_STEP:.0e} (a shorter step_s, or a larger soil.dt_s)"
        )
    work = float(per_step) * plan.n_steps * soil_config.deposit.n_grains
    limit = float(plan.max_grain_steps)
    if work > limit:
        raise SceneError(
            f"the run is not allowed: it needs at least {work:.3g} grain-steps (`sandframe bench` measures "
            f"this machine's grain-steps per second); expected at most run.max_grain_steps = {limit:.3g} "
            "(a shorter run, fewer grains, or raise run.max_grain_steps if you mean it)"
        )


def soil_outputs(record_energy: bool = False) -> tuple[str, ...]:
    """The SoilDeposit FMU's outputs a run records by default (soil_fmu.config.OUTPUTS; the
    kinetic energy only with record_energy, it is 0 otherwise), probes apart."""
    from soil_fmu.config import OUTPUTS

    return tuple(name for name, _ in OUTPUTS if record_energy or name != "kinetic_energy")


def probe_signals(n_probes: int) -> tuple[str, ...]:
    """The soil FMU's probe outputs of a deposit with ``n_probes`` layer interfaces."""
    from soil_fmu.config import PROBE_OUTPUTS

    wanted = {f"probe{k}_" for k in range(1, n_probes + 1)}
    return tuple(name for name, _ in PROBE_OUTPUTS if name[: name.index("_") + 1] in wanted)


@functools.cache
def _soil_output_names() -> frozenset[str]:
    from soil_fmu.config import OUTPUTS, PROBE_OUTPUTS

    return frozenset(n for n, _ in OUTPUTS + PROBE_OUTPUTS)


def is_soil_signal(name: str) -> bool:
    """Whether a recorded signal comes from the soil FMU (not a frame's, not the bedrock twin's)."""
    return name in _soil_output_names()


def frame_outputs() -> tuple[str, ...]:
    """The CrackedFrame FMU's outputs as built by default (frame_fmu.config.output_names); a
    run records what the built FMU's modelDescription lists (master.cosim.loop.frame_signals_of)."""
    from frame_fmu.config import output_names

    return output_names()


BEDROCK_SIGNALS = ("bedrock_acceleration",)


def _default_bedrock() -> dict:
    return {"kind": "displacement", "amplitude": DEFAULT_AMPLITUDE, "frequency_hz": DEFAULT_FREQUENCY_HZ}


@dataclass(frozen=True)
class Plan:
    """What a scene asks for: which FMUs run, their parameters, the step and the signals.

    Frozen: a changed scene is a new plan, validated again (:meth:`with_changes`). Build one
    from a scene with :func:`load` or :func:`plan_from_dict`."""

    name: str
    duration_s: float = 0.5
    step_s: float = 1e-3
    order: str = "gauss-seidel"
    output_interval_steps: int = 1
    bedrock: dict = field(default_factory=_default_bedrock)
    soil: dict | None = None
    structure: dict | None = None
    sweep: dict | None = None
    variants: dict[str, dict] | None = None  # label -> parameters, set by programs (reproduce)
    signals: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    signals_are_default: bool = True  # no [outputs] signals: record all the FMUs' outputs
    analysis: dict = field(default_factory=dict)  # [analysis]: damping, smoothing_b (analysis.site)
    start_from: tuple | None = None  # (run folder, t [s]): fork the soil from a checkpoint
    max_grain_steps: float = 1e12  # refuse a run estimated above this many grain-steps
    # The scene as given (TOML text) and the folder its relative paths are taken from: what a
    # run folder's scene.toml records. None for a plan changed in Python (with_changes).
    source_text: str | None = field(default=None, compare=False, repr=False)
    source_dir: str | None = field(default=None, compare=False, repr=False)

    def with_changes(self, **changes) -> "Plan":
        """A new plan with ``changes`` (dataclass fields), checked as a whole again; its
        warnings are the new plan's own. ``signals=None`` picks every available signal."""
        pick_all = "signals" in changes and changes["signals"] is None
        if pick_all:
            changes = {**changes, "signals": (), "signals_are_default": True}
        plan = dataclasses.replace(self, warnings=(), source_text=None, source_dir=None, **changes)
        if pick_all:
            plan = dataclasses.replace(plan, signals=plan.available_signals())
        return dataclasses.replace(plan, warnings=_check_run(plan))

    @property
    def structures(self) -> dict[str, dict]:
        """label -> CrackedFrame parameters: one per sweep value (all driven by the same soil
        output), or a single one labelled ''."""
        if self.variants is not None:
            return {label: dict(p) for label, p in self.variants.items()}
        if self.structure is None:
            return {}
        if not self.sweep:
            return {"": dict(self.structure)}
        key = self.sweep["key"]
        return {f"{key}={v}": {**self.structure, key: v} for v in self.sweep["values"]}

    def frame_signals(self) -> tuple[str, ...]:
        """Every structure's default outputs, prefixed with its label where there are several."""
        outputs = frame_outputs() if self.structures else ()
        return tuple(s if not label else f"{label}/{s}" for label in self.structures for s in outputs)

    @property
    def n_steps(self) -> int:
        """Communication steps of the run."""
        return max(1, round(self.duration_s / self.step_s))

    def soil_parameters(self) -> dict:
        """The SoilDeposit FMU's parameters: [soil] plus the base motion from [bedrock]."""
        params = dict(self.soil or {})
        b = self.bedrock
        params["excitation_kind"] = b.get("kind", "displacement")
        for key in _SOIL_FROM_BEDROCK[1:]:
            if key in b:
                params[key] = b[key]
        return params

    @property
    def n_probes(self) -> int:
        """Layer interfaces the soil FMU measures: n_layers - 1 with [soil] record_probes."""
        if not (self.soil or {}).get("record_probes", False):
            return 0
        return int(self.soil.get("n_layers", 4)) - 1

    def available_signals(self) -> tuple[str, ...]:
        """Every signal this plan's FMUs (or the bedrock twin) can record."""
        if self.soil is not None:
            sig = soil_outputs(bool(self.soil.get("record_energy", False))) + probe_signals(self.n_probes)
        else:
            sig = BEDROCK_SIGNALS
        return sig + self.frame_signals()


def key_defaults() -> dict[str, dict]:
    """The default of each key of the master's own tables (what a scene that omits it gets)."""
    plan = {f.name: f.default for f in dataclasses.fields(Plan) if f.default is not dataclasses.MISSING}
    bedrock = _default_bedrock() | {"band_low_hz": DEFAULT_BAND_HZ[0], "band_high_hz": DEFAULT_BAND_HZ[1]}
    return {"run": {k: plan.get(k) for k in SCHEMA["run"]}, "bedrock": bedrock}


def _check_table(path: str, table, schema: dict) -> dict:
    if not isinstance(table, dict):
        raise SceneError(f"[{path}] is not allowed as {table!r}: expected a table")
    out = {}
    for key, value in table.items():
        if key not in schema:
            raise SceneError(
                f"{path}.{key} is not a known key{did_you_mean(key, schema)}; allowed: {', '.join(schema)}"
            )
        check = schema[key]
        out[key] = value if check is None else check(f"{path}.{key}", value)
    return out


def plan_from_dict(data: dict, name: str = "scene", base_dir: Path | None = None) -> Plan:
    """A validated plan; a relative record_file is taken from ``base_dir`` (the scene's folder)."""
    for section in data:
        if section not in SCHEMA:
            hint = did_you_mean(section, SCHEMA, "'[{}]'")
            raise SceneError(f"[{section}] is not a known section{hint}; allowed: {', '.join(SCHEMA)}")
    run = _check_table("run", data.get("run", {}), SCHEMA["run"])
    start_from = run.pop("start_from", None)
    f: dict = {"name": name, **run}
    if start_from is not None:
        f["start_from"] = _parse_start_from(start_from, base_dir)
    given = _check_table("bedrock", data.get("bedrock", {}), SCHEMA["bedrock"])
    bedrock = {**_default_bedrock(), **given}
    if bedrock["kind"] in BROADBAND_AMPLITUDE_M_S2:
        bedrock.setdefault("band_low_hz", DEFAULT_BAND_HZ[0])
        bedrock.setdefault("band_high_hz", DEFAULT_BAND_HZ[1])
        if "amplitude" not in given:
            bedrock["amplitude"] = BROADBAND_AMPLITUDE_M_S2[bedrock["kind"]]
        if "signal_duration_s" not in given:  # the whole run, from its start
            duration = f.get("duration_s", Plan.__dataclass_fields__["duration_s"].default)
            offset = f["start_from"][1] if f.get("start_from") else 0.0
            bedrock["signal_duration_s"] = float(duration) + float(offset)
    if bedrock.get("kind") == "record" and not bedrock.get("record_file"):
        raise SceneError("bedrock.record_file is missing: expected a file path for kind = 'record'")
    rec = bedrock.get("record_file")
    if rec and base_dir is not None and not Path(rec).is_absolute():
        bedrock["record_file"] = str((Path(base_dir) / rec).resolve())
    f["bedrock"] = bedrock
    soil_table, frame_table = core_tables()
    if "soil" in data:
        f["soil"] = _check_params("soil", soil_table, data["soil"])
    if "structure" in data:
        f["structure"] = _check_params("structure", frame_table, data["structure"])
    if "sweep" in data:
        if "structure" not in f:
            raise SceneError("[sweep] needs a [structure]: it varies one structure parameter")
        sweep = _check_table("sweep", data["sweep"], SCHEMA["sweep"])
        key, values = sweep.get("key"), sweep.get("values")
        names = [p.name for p in frame_table]
        if key not in names:
            raise SceneError(f"sweep.key = {key!r} is not a structure parameter{did_you_mean(key, names)}")
        if not isinstance(values, list) or not values:
            raise SceneError(f"sweep.values = {values!r} is not allowed: expected a non-empty list")
        f["sweep"] = {
            "key": key,
            "values": [
                _check_params(f"sweep.values[{k}]", frame_table, {key: v})[key] for k, v in enumerate(values)
            ],
        }
    if "soil" not in f and "structure" not in f:
        raise SceneError("a scene needs [soil], [structure] or both: it has neither")
    available = Plan(**f).available_signals()
    outputs = _check_table("outputs", data.get("outputs", {}), SCHEMA["outputs"])
    signals = outputs.get("signals", list(available))
    if not isinstance(signals, list):
        raise SceneError(f"outputs.signals = {signals!r} is not allowed: expected a list of names")
    for s in signals:
        if s not in available:
            raise SceneError(
                f"outputs.signals: {s!r} is not produced by this scene{did_you_mean(s, available)}; "
                f"available: {', '.join(available)}"
            )
    f.update(signals=tuple(signals), signals_are_default="signals" not in outputs)
    f["analysis"] = _check_table("analysis", data.get("analysis", {}), SCHEMA["analysis"])
    plan = Plan(**f)
    notes = (
        ("[study] is read by `sandframe study`; this runs the base scene once",) if "study" in data else ()
    )
    return dataclasses.replace(plan, warnings=notes + _check_run(plan))


def _parse_start_from(text: str, base_dir) -> tuple:
    """'RUN_DIR@t' -> (run folder, t [s]); the folder relative to the scene's."""
    folder, sep, t = text.rpartition("@")
    try:
        t_s = float(t)
    except ValueError:
        t_s = math.nan
    if not sep or not folder or not math.isfinite(t_s) or t_s <= 0:
        raise SceneError(f"run.start_from = {text!r} is not allowed: expected 'RUN_DIR@t' with t > 0 [s]")
    path = Path(folder)
    if base_dir is not None and not path.is_absolute():
        path = Path(base_dir) / path
    if not (path / "run.json").is_file():
        raise SceneError(f"run.start_from = {text!r} is not allowed: {path} is not a checkpointed run folder")
    return (str(path.resolve()), t_s)


def _check_fork(plan: Plan) -> None:
    """A fork starts from the saved soil state of another run: its [soil] must be that run's
    (the state is of that deposit) and its start time a whole number of this run's steps."""
    run_dir, t_fork = plan.start_from
    k = round(t_fork / plan.step_s)
    if abs(k * plan.step_s - t_fork) > 1e-9 * max(1.0, t_fork):
        raise SceneError(
            f"run.start_from = ...@{t_fork:g} is not allowed: expected a whole number of run.step_s = "
            f"{plan.step_s} s"
        )
    try:
        saved = tomllib.loads((Path(run_dir) / "scene.toml").read_text(encoding="utf-8")).get("soil")
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as err:
        raise SceneError(f"run.start_from: {run_dir}/scene.toml cannot be read ({err})") from None
    soil_table, _ = core_tables()
    theirs = _check_params("soil", soil_table, saved or {})
    ours = plan.soil or {}
    defaults = {p.name: p.default for p in soil_table}

    def value(table, key):
        return table.get(key, defaults.get(key))

    differ = [k for k in sorted(set(theirs) | set(ours)) if value(theirs, k) != value(ours, k)]
    if differ:
        key, also = differ[0], f" (also different: {', '.join(differ[1:])})" if differ[1:] else ""
        raise SceneError(
            f"run.start_from: soil.{key} = {value(ours, key)!r} is not allowed: the saved state is of the "
            f"deposit with soil.{key} = {value(theirs, key)!r} ({run_dir}/scene.toml); a fork keeps the "
            f"soil parameters{also}"
        )


def _check_run(plan: Plan) -> tuple[str, ...]:
    """The run as a whole: a whole number of steps, a recording that records, the cores'
    range checks on every FMU's parameters; returns the warnings a user should read."""
    if plan.duration_s < plan.step_s:
        raise SceneError(
            f"run.duration_s = {plan.duration_s} is not allowed: expected >= run.step_s = {plan.step_s}"
        )
    steps = plan.duration_s / plan.step_s
    if abs(steps - round(steps)) > 1e-6 * max(1.0, steps):
        raise SceneError(
            f"run.duration_s = {plan.duration_s} is not allowed: expected a whole number of run.step_s = "
            f"{plan.step_s} (it is {steps:.6g} steps; e.g. {round(steps) * plan.step_s:.6g} s)"
        )
    if plan.output_interval_steps > plan.n_steps or plan.n_steps % plan.output_interval_steps:
        raise SceneError(
            f"run.output_interval_steps = {plan.output_interval_steps} is not allowed: expected a divisor "
            f"of the run's {plan.n_steps} steps (so that the run's end is recorded)"
        )
    from frame_fmu.config import StructureConfig
    from soil_fmu.config import SoilConfig

    from .bedrock import Bedrock

    if plan.start_from is not None:
        if plan.soil is None:
            raise SceneError("run.start_from forks a saved soil state: the scene needs a [soil]")
        from .checkpoint import find

        try:
            find(plan.start_from[0], plan.start_from[1], plan.step_s)
        except ValueError as err:
            raise SceneError(f"run.start_from: {err}") from None
        _check_fork(plan)
    if plan.soil is not None:
        soil_config = _validate_with_core("soil", SoilConfig.from_parameters, plan.soil_parameters())
    else:
        soil_config = None
    _check_work(plan, soil_config)
    try:
        # The base motion once: the soil config has read the record already; without soil the
        # bedrock twin reads and checks it.
        if soil_config is not None:
            exc = soil_config.excitation
            t_rec, pad = (exc.record_time_s, exc.record_pad) if exc.kind in RECORD_KINDS else (None, True)
        else:
            bedrock = Bedrock(plan.bedrock)
            t_rec, pad = (bedrock.t_rec, bedrock.pad) if bedrock.kind in RECORD_KINDS else (None, True)
        if t_rec is not None:  # the run's whole span, a fork's included: t_fork .. t_fork + duration
            t_fork = 0.0 if plan.start_from is None else round(plan.start_from[1] / plan.step_s) * plan.step_s
            check_coverage(t_rec, t_fork + plan.n_steps * plan.step_s, "bedrock.record_file", pad)
    except ValueError as err:
        raise SceneError(str(err)) from None
    for label, params in plan.structures.items():
        section = f"structure ({label})" if label else "structure"
        _validate_with_core(
            section, lambda p: StructureConfig.from_parameters(p).substeps(plan.step_s), params
        )
    b = plan.bedrock
    nyquist = 0.5 / plan.step_s
    warnings = []
    if b["kind"] in ("displacement", "velocity", "acceleration"):
        f = float(b["frequency_hz"])
        if f > nyquist:
            warnings.append(
                f"bedrock.frequency_hz = {f:g} Hz is above the Nyquist frequency 1/(2 h) = {nyquist:g} Hz of "
                f"run.step_s = {plan.step_s} s: the step-mean signals alias or vanish; "
                f"use step_s < {0.5 / f:.3g} s"
            )
    if soil_config is not None:
        dep = soil_config.deposit
        run_mu = min(layer.friction for layer in dep.layers)
        if dep.settle_friction > run_mu and soil_config.density_target is None:
            warnings.append(
                f"soil: the deposit settles with friction {dep.settle_friction:g} but is shaken with "
                f"{run_mu:g}: a packing held up by more friction than it has compacts when the run starts "
                "(measured on example3_loose, settled at 0.8 and shaken at 0.5: the surface sank 71 mm of "
                "1.9 m in the first second); set settle_friction <= friction for a stable start"
            )
    return tuple(warnings)


def resolve(scene: str | Path | None) -> Path:
    """A scene path, or the name of a shipped scene (``default`` when None)."""
    if scene is None:
        scene = "default"
    p = Path(scene)
    if p.is_file():
        return p
    shipped = SCENE_DIR / f"{scene}.toml"
    if "/" not in str(scene) and shipped.is_file():
        return shipped
    if p.is_dir():
        raise SceneError(
            f"scene {str(scene)!r} is a folder; expected a scene file (.toml) or a shipped scene name"
        )
    names = sorted(q.stem for q in SCENE_DIR.glob("*.toml"))
    raise SceneError(
        f"scene {str(scene)!r} is neither a file nor a shipped scene; shipped: {', '.join(names)}"
    )


def load(scene: str | Path | None) -> Plan:
    """The validated plan of a scene file or shipped scene name."""
    path = resolve(scene)
    try:
        text = path.read_text(encoding="utf-8")
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"{path}: not valid TOML: {err}") from err
    except (OSError, UnicodeDecodeError) as err:
        raise SceneError(f"scene {str(path)!r} cannot be read: {err}") from err
    plan = plan_from_dict(data, name=path.stem, base_dir=path.parent)
    return dataclasses.replace(plan, source_text=text, source_dir=str(path.resolve().parent))


def shipped_scenes() -> list[tuple[str, str]]:
    """(name, first comment line) of every shipped scene."""
    out = []
    for p in sorted(SCENE_DIR.glob("*.toml")):
        first = p.read_text().splitlines()[0] if p.read_text() else ""
        out.append((p.stem, first.lstrip("# ").strip()))
    return out
