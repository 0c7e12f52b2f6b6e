"""Scene files (TOML) -> a validated plan of which FMUs run, with which parameters.

    [run]        duration_s, step_s, order ('gauss-seidel' | 'jacobi'), output_interval_steps
    [bedrock]    kind ('displacement' | 'velocity' | 'acceleration' | 'record'), amplitude,
                 frequency_hz, record_file
    [soil]       SoilDeposit parameters (width_m, n_grains, preset, friction, ...); absent:
                 no soil FMU, the bedrock motion drives the structure directly
    [structure]  CrackedFrame parameters (structure_kind, storey_crack_depth_ratios, ...);
                 absent: a soil-only site-response run
    [outputs]    signals = [...] (default: all the plan's signals)

Unknown keys, wrong types and out-of-range values are refused with the key path,
the value and what is allowed ("did you mean" for near misses).
"""

import difflib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

SCENE_DIR = Path(__file__).resolve().parent / "scenes"


class SceneError(ValueError):
    pass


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


def _string(path, v):
    if not isinstance(v, str):
        raise SceneError(f"{path} = {v!r} is not allowed: expected a string")
    return v


def _bool(path, v):
    if not isinstance(v, bool):
        raise SceneError(f"{path} = {v!r} is not allowed: expected true or false")
    return v


def _list_or_num(lo=None, hi=None, hi_open=False):
    def check(path, v):
        items = v if isinstance(v, list) else [v]
        for k, x in enumerate(items):
            p = f"{path}[{k}]" if isinstance(v, list) else path
            if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
                raise SceneError(f"{p} = {x!r} is not allowed: expected a finite number")
            if lo is not None and x < lo:
                raise SceneError(f"{p} = {x!r} is not allowed: expected >= {lo}")
            if hi is not None and (x >= hi if hi_open else x > hi):
                raise SceneError(f"{p} = {x!r} is not allowed: expected {'<' if hi_open else '<='} {hi}")
        return ",".join(repr(float(x)) for x in items)

    return check


POS = _num(0.0, lo_open=True)
NONNEG = _num(0.0)
SCHEMA = {
    "run": {
        "duration_s": POS,
        "step_s": POS,
        "order": _choice("gauss-seidel", "jacobi"),
        "output_interval_steps": _num(1, integer=True),
    },
    "bedrock": {
        "kind": _choice("displacement", "velocity", "acceleration", "record"),
        "amplitude": _num(),
        "frequency_hz": POS,
        "record_file": _string,
    },
    "soil": {
        "width_m": POS,
        "n_layers": _num(1, integer=True),
        "n_grains": _num(1, integer=True),
        "deposit_height_m": POS,
        "preset": _choice("dense", "medium", "loose"),
        "density_kg_m3": POS,
        "k_n": POS,
        "k_s": NONNEG,
        "restitution": _num(0.0, 1.0, lo_open=True),
        "friction": NONNEG,
        "rolling_friction": NONNEG,
        "mass_model": _choice("sphere", "disk"),
        "disk_thickness_m": POS,
        "gravity_m_s2": NONNEG,
        "seed": _num(0, integer=True),
        "dt_fraction": _num(0.0, 0.3, lo_open=True),
        "dt_s": NONNEG,
        "allow_unstable": _bool,
        "threads": _num(0, integer=True),
        "surface_band_diameters": POS,
    },
    "structure": {
        "structure_kind": _choice("frame", "column"),
        "youngs_modulus_pa": POS,
        "poisson": _num(0.0, 0.49),
        "section_width_m": POS,
        "section_depth_m": POS,
        "column_length_m": POS,
        "column_density_kg_m3": POS,
        "column_elements": _num(1, 2000, integer=True),
        "column_crack_depth_ratio": _num(0.0, 0.999999),
        "column_crack_element": _num(0, integer=True),
        "column_top_mass_kg": NONNEG,
        "storey_heights_m": _list_or_num(0.0),
        "floor_masses_kg": _list_or_num(0.0),
        "columns_per_storey": _num(1, integer=True),
        "storey_crack_depth_ratios": _list_or_num(0.0, 1.0, True),
        "damping_kind": _choice("modal", "rayleigh", "none"),
        "damping_ratio": _num(0.0, 0.999),
        "damping_mode_i": _num(1, integer=True),
        "damping_mode_j": _num(1, integer=True),
        "rayleigh_beta_mass_1_s": NONNEG,
        "rayleigh_beta_stiffness_s": NONNEG,
        "max_internal_step_s": NONNEG,
    },
    "sweep": {"key": _string, "values": None},
    "outputs": {"signals": None},
}

SOIL_SIGNALS = (
    "surface_acceleration",
    "surface_velocity",
    "surface_displacement",
    "bedrock_acceleration",
    "bedrock_velocity",
    "bedrock_displacement",
    "base_force",
    "max_overlap_ratio",
)
FRAME_SIGNALS = tuple(
    f"node{j}.{q}" for j in range(1, 5) for q in ("displacement", "velocity", "acceleration")
) + ("base_reaction_force",)
BEDROCK_SIGNALS = ("bedrock_acceleration",)
UNITS = {"acceleration": "m/s2", "velocity": "m/s", "displacement": "m", "force": "N", "ratio": "-"}


def unit_of(signal: str) -> str:
    for key, unit in UNITS.items():
        if signal.endswith(key):
            return unit
    return "-"


@dataclass
class Plan:
    """What a scene asks for: which FMUs run, their parameters, the step and the signals."""

    name: str
    duration_s: float = 0.5
    step_s: float = 1e-3
    order: str = "gauss-seidel"
    output_interval_steps: int = 1
    bedrock: dict = field(
        default_factory=lambda: {"kind": "displacement", "amplitude": 4e-4, "frequency_hz": 20.0}
    )
    soil: dict | None = None
    structure: dict | None = None
    sweep: dict | None = None
    variants: dict[str, dict] | None = None  # label -> parameters, set by programs (reproduce)
    signals: tuple[str, ...] = ()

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
        return tuple(s if not label else f"{label}/{s}" for label in self.structures for s in FRAME_SIGNALS)

    @property
    def n_steps(self) -> int:
        return max(1, round(self.duration_s / self.step_s))

    def soil_parameters(self) -> dict:
        params = dict(self.soil or {})
        b = self.bedrock
        params["excitation_kind"] = b.get("kind", "displacement")
        for key in ("amplitude", "frequency_hz", "record_file"):
            if key in b:
                params[key] = b[key]
        return params

    def available_signals(self) -> tuple[str, ...]:
        sig = SOIL_SIGNALS if self.soil is not None else BEDROCK_SIGNALS
        return sig + self.frame_signals()


def _check_table(path: str, table, schema: dict) -> dict:
    if not isinstance(table, dict):
        raise SceneError(f"[{path}] is not allowed as {table!r}: expected a table")
    out = {}
    for key, value in table.items():
        if key not in schema:
            near = difflib.get_close_matches(key, schema, n=1)
            hint = f" (did you mean '{near[0]}'?)" if near else ""
            raise SceneError(f"{path}.{key} is not a known key{hint}; allowed: {', '.join(schema)}")
        check = schema[key]
        out[key] = value if check is None else check(f"{path}.{key}", value)
    return out


def plan_from_dict(data: dict, name: str = "scene") -> Plan:
    for section in data:
        if section not in SCHEMA:
            near = difflib.get_close_matches(section, SCHEMA, n=1)
            hint = f" (did you mean '[{near[0]}]'?)" if near else ""
            raise SceneError(f"[{section}] is not a known section{hint}; allowed: {', '.join(SCHEMA)}")
    run = _check_table("run", data.get("run", {}), SCHEMA["run"])
    plan = Plan(name=name, **run)
    if "bedrock" in data:
        plan.bedrock = {**plan.bedrock, **_check_table("bedrock", data["bedrock"], SCHEMA["bedrock"])}
    if plan.bedrock.get("kind") == "record" and not plan.bedrock.get("record_file"):
        raise SceneError("bedrock.record_file is missing: expected a file path for kind = 'record'")
    if "soil" in data:
        plan.soil = _check_table("soil", data["soil"], SCHEMA["soil"])
    if "structure" in data:
        plan.structure = _check_table("structure", data["structure"], SCHEMA["structure"])
    if "sweep" in data:
        if plan.structure is None:
            raise SceneError("[sweep] needs a [structure]: it varies one structure parameter")
        sweep = _check_table("sweep", data["sweep"], SCHEMA["sweep"])
        key, values = sweep.get("key"), sweep.get("values")
        if key not in SCHEMA["structure"]:
            near = difflib.get_close_matches(str(key), SCHEMA["structure"], n=1)
            hint = f" (did you mean '{near[0]}'?)" if near else ""
            raise SceneError(f"sweep.key = {key!r} is not a structure parameter{hint}")
        if not isinstance(values, list) or not values:
            raise SceneError(f"sweep.values = {values!r} is not allowed: expected a non-empty list")
        plan.sweep = {
            "key": key,
            "values": [SCHEMA["structure"][key](f"sweep.values[{k}]", v) for k, v in enumerate(values)],
        }
    if plan.soil is None and plan.structure is None:
        raise SceneError("a scene needs [soil], [structure] or both: it has neither")
    available = plan.available_signals()
    outputs = _check_table("outputs", data.get("outputs", {}), SCHEMA["outputs"])
    signals = outputs.get("signals", list(available))
    if not isinstance(signals, list):
        raise SceneError(f"outputs.signals = {signals!r} is not allowed: expected a list of names")
    for s in signals:
        if s not in available:
            near = difflib.get_close_matches(str(s), available, n=1)
            hint = f" (did you mean '{near[0]}'?)" if near else ""
            raise SceneError(
                f"outputs.signals: {s!r} is not produced by this scene{hint}; "
                f"available: {', '.join(available)}"
            )
    plan.signals = tuple(signals)
    if plan.duration_s < plan.step_s:
        raise SceneError(
            f"run.duration_s = {plan.duration_s} is not allowed: expected >= run.step_s = {plan.step_s}"
        )
    return plan


def resolve(scene: str | Path | None) -> Path:
    """A scene path, or the name of a shipped scene (``default`` when None)."""
    if scene is None:
        scene = "default"
    p = Path(scene)
    if p.exists():
        return p
    shipped = SCENE_DIR / f"{scene}.toml"
    if shipped.exists():
        return shipped
    names = sorted(q.stem for q in SCENE_DIR.glob("*.toml"))
    raise SceneError(
        f"scene {str(scene)!r} is neither a file nor a shipped scene; shipped: {', '.join(names)}"
    )


def load(scene: str | Path | None) -> Plan:
    path = resolve(scene)
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"{path}: not valid TOML: {err}") from err
    plan = plan_from_dict(data, name=path.stem)
    rec = plan.bedrock.get("record_file")
    if rec and not Path(rec).is_absolute():
        plan.bedrock["record_file"] = str((path.parent / rec).resolve())
    return plan


def shipped_scenes() -> list[tuple[str, str]]:
    out = []
    for p in sorted(SCENE_DIR.glob("*.toml")):
        first = p.read_text().splitlines()[0] if p.read_text() else ""
        out.append((p.stem, first.lstrip("# ").strip()))
    return out
