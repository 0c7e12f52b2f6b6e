"""Scenes from files and dictionaries: the shipped scenes, a name or a path resolved, the TOML
read and turned into a validated :class:`.plan.Plan`."""

import dataclasses
import math
import tomllib
from pathlib import Path

from sandframe_common.broadband import DEFAULT_BAND_HZ
from sandframe_common.params import did_you_mean

from .checks import check_run
from .plan import Plan, default_bedrock
from .schema import (
    BROADBAND_AMPLITUDE_M_S2,
    SCHEMA,
    SceneError,
    check_keys_of_kind,
    check_params,
    check_table,
    core_tables,
)

SCENE_DIR = Path(__file__).resolve().parents[2] / "scenes"  # master/scenes, shipped as package data


def key_defaults() -> dict[str, dict]:
    """The default of each key of the master's own tables (what a scene that omits it gets)."""
    plan = {f.name: f.default for f in dataclasses.fields(Plan) if f.default is not dataclasses.MISSING}
    bedrock = default_bedrock() | {"band_low_hz": DEFAULT_BAND_HZ[0], "band_high_hz": DEFAULT_BAND_HZ[1]}
    return {"run": {k: plan.get(k) for k in SCHEMA["run"]}, "bedrock": bedrock}


def plan_from_dict(data: dict, name: str = "scene", base_dir: Path | None = None) -> Plan:
    """A validated plan; a relative record_file is taken from ``base_dir`` (the scene's folder)."""
    for section in data:
        if section not in SCHEMA:
            hint = did_you_mean(section, SCHEMA, "'[{}]'")
            raise SceneError(f"[{section}] is not a known section{hint}; allowed: {', '.join(SCHEMA)}")
    run = check_table("run", data.get("run", {}), SCHEMA["run"])
    start_from = run.pop("start_from", None)
    f: dict = {"name": name, **run}
    if start_from is not None:
        f["start_from"] = parse_start_from(start_from, base_dir)
    # Without [bedrock], the paper's vertical harmonic, unless the scene moves its base
    # horizontally ([bedrock_x] alone): then the base is still vertically.
    vertical = default_bedrock() if "bedrock_x" not in data or "bedrock" in data else still_bedrock()
    f["bedrock"] = motion_table("bedrock", data.get("bedrock", {}), vertical, f, base_dir)
    if "bedrock_x" in data:
        given = data["bedrock_x"]
        if not isinstance(given, dict) or "kind" not in given:
            raise SceneError(
                "bedrock_x.kind is missing: expected the horizontal motion's kind (as in [bedrock])"
            )
        f["bedrock_x"] = motion_table("bedrock_x", given, default_bedrock(), f, base_dir)
    soil_table, frame_table = core_tables()
    if "soil" in data:
        f["soil"] = check_params("soil", soil_table, data["soil"])
    if "structure" in data:
        f["structure"] = check_params("structure", frame_table, data["structure"])
    if "sweep" in data:
        if "structure" not in f:
            raise SceneError("[sweep] needs a [structure]: it varies one structure parameter")
        sweep = check_table("sweep", data["sweep"], SCHEMA["sweep"])
        key, values = sweep.get("key"), sweep.get("values")
        names = [p.name for p in frame_table]
        if key not in names:
            raise SceneError(f"sweep.key = {key!r} is not a structure parameter{did_you_mean(key, names)}")
        if not isinstance(values, list) or not values:
            raise SceneError(f"sweep.values = {values!r} is not allowed: expected a non-empty list")
        f["sweep"] = {
            "key": key,
            "values": [
                check_params(f"sweep.values[{k}]", frame_table, {key: v})[key] for k, v in enumerate(values)
            ],
        }
    if "soil" not in f and "structure" not in f:
        raise SceneError("a scene needs [soil], [structure] or both: it has neither")
    available = Plan(**f).available_signals()
    outputs = check_table("outputs", data.get("outputs", {}), SCHEMA["outputs"])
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
    f["analysis"] = check_table("analysis", data.get("analysis", {}), SCHEMA["analysis"])
    plan = Plan(**f)
    notes = (
        ("[study] is read by `sandframe study`; this runs the base scene once",) if "study" in data else ()
    )
    return dataclasses.replace(plan, warnings=notes + check_run(plan))


def still_bedrock() -> dict:
    """A base that does not move along one axis (kind 'none')."""
    return {**default_bedrock(), "kind": "none", "amplitude": 0.0}


def motion_table(name: str, table, defaults: dict, run: dict, base_dir) -> dict:
    """One axis's base motion ([bedrock] or [bedrock_x]) checked and completed: its kind's
    defaults (a broadband kind's band, amplitude and length: the whole run), the record's path
    taken from the scene's folder."""
    given = check_table(name, table, SCHEMA[name])
    check_keys_of_kind(given, name)
    motion = {**defaults, **given}
    if motion["kind"] in BROADBAND_AMPLITUDE_M_S2:
        motion.setdefault("band_low_hz", DEFAULT_BAND_HZ[0])
        motion.setdefault("band_high_hz", DEFAULT_BAND_HZ[1])
        if "amplitude" not in given:
            motion["amplitude"] = BROADBAND_AMPLITUDE_M_S2[motion["kind"]]
        if "signal_duration_s" not in given:  # the whole run, from its start
            duration = run.get("duration_s", Plan.__dataclass_fields__["duration_s"].default)
            offset = run["start_from"][1] if run.get("start_from") else 0.0
            motion["signal_duration_s"] = float(duration) + float(offset)
    if motion["kind"] == "none" and "amplitude" not in given:
        motion["amplitude"] = 0.0
    if motion.get("kind") == "record" and not motion.get("record_file"):
        raise SceneError(f"{name}.record_file is missing: expected a file path for kind = 'record'")
    rec = motion.get("record_file")
    if rec and base_dir is not None and not Path(rec).is_absolute():
        motion["record_file"] = str((Path(base_dir) / rec).resolve())
    return motion


def parse_start_from(text: str, base_dir) -> tuple:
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
    data, path, text = read_tables(scene)
    plan = plan_from_dict(data, name=path.stem, base_dir=path.parent)
    return dataclasses.replace(plan, source_text=text, source_dir=str(path.resolve().parent))


def read_tables(scene: str | Path | None) -> tuple[dict, Path, str]:
    """(the tables, the file, its text) of a scene file or shipped scene name, not yet
    validated (a study or a deposit test changes them first); a file that cannot be read or is
    not TOML refused naming it."""
    path = resolve(scene)
    try:
        text = path.read_text(encoding="utf-8")
        return tomllib.loads(text), path, text
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"{path}: not valid TOML: {err}") from err
    except (OSError, UnicodeDecodeError) as err:
        raise SceneError(f"scene {str(path)!r} cannot be read: {err}") from err


def shipped_scenes() -> list[tuple[str, str]]:
    """(name, first comment line) of every shipped scene."""
    out = []
    for p in sorted(SCENE_DIR.glob("*.toml")):
        first = p.read_text().splitlines()[0] if p.read_text() else ""
        out.append((p.stem, first.lstrip("# ").strip()))
    return out
