"""The scene's tables and keys: the master's own schema (with what each key means, from which
the documentation's parameter reference is generated), the FMUs' parameter tables for [soil] and
[structure], and the checks of keys and types that name the key path, the value and what is
allowed."""

import math

from sandframe_common.errors import ConfigError
from sandframe_common.params import did_you_mean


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
        "kind": _choice("displacement", "velocity", "acceleration", "record", "white_noise", "sweep", "none"),
        "amplitude": _num(),
        "frequency_hz": POS,
        "ramp_cycles": _num(0, 1000, integer=True),
        "record_file": _string,
        "record_scale": _num(),
        "record_start_s": NONNEG,
        "record_end_s": NONNEG,
        "record_pad": _boolean,
        "record_taper_s": NONNEG,
        "record_baseline": _boolean,
        "band_low_hz": POS,
        "band_high_hz": POS,
        "noise_seed": _num(0, 2**31 - 1, integer=True),  # an FMI Integer: 32 bits
        "signal_duration_s": POS,
    },
    "bedrock_x": None,  # the keys of [bedrock] (below)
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
SCHEMA["bedrock_x"] = SCHEMA["bedrock"]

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
        "max_grain_steps": "refuse a run estimated above this many grain-steps (the soil) or "
        "degree-of-freedom steps (the structures) [-]",
    },
    "bedrock": {
        "kind": "'displacement', 'velocity', 'acceleration' (A sin 2 pi f t of that quantity), "
        "'record', 'white_noise', 'sweep' or 'none' (the base still vertically: with [bedrock_x], a "
        "horizontal motion alone; the default when a scene gives [bedrock_x] and no [bedrock])",
        "amplitude": "A of the harmonic [m, m/s or m/s2]; white noise: RMS, sweep: peak [m/s2]",
        "frequency_hz": "f of the harmonic [Hz]",
        "ramp_cycles": "raise the amplitude over N cycles, (1 - cos) / 2 (0: the paper's impulsive start)",
        "record_file": "a PEER NGA .AT2 file or two columns (time, acceleration; a units line optional)",
        "record_scale": "multiplies the record's accelerations [-]",
        "record_start_s": "start of the record's window; it becomes t = 0 [s]",
        "record_end_s": "end of the record's window [s]",
        "record_pad": "zero acceleration outside the record instead of refusing a run it does not cover",
        "record_taper_s": "a cosine taper at each end of the record's window [s]: the base starts and "
        "ends at rest",
        "record_baseline": "remove the displacement drift a window builds when its base starts from rest "
        "while the ground was moving (a cubic fitted to the displacement, its second derivative "
        "subtracted)",
        "band_low_hz": "white noise / sweep: lowest frequency [Hz]",
        "band_high_hz": "white noise / sweep: highest frequency [Hz]",
        "noise_seed": "white noise: the generator's seed [-]",
        "signal_duration_s": "white noise / sweep: length of the signal, tapered at both ends [s] "
        "(default: the run)",
    },
    "bedrock_x": {
        "kind": "the horizontal (x) base motion, along the periodic column's width: the same kinds as "
        "[bedrock] (a PEER .AT2 is usually a horizontal component); with [bedrock], a two-component "
        "motion",
        **{
            key: "as in [bedrock], for the horizontal component"
            for key in (
                "amplitude",
                "frequency_hz",
                "ramp_cycles",
                "record_file",
                "record_scale",
                "record_start_s",
                "record_end_s",
                "record_pad",
                "record_taper_s",
                "record_baseline",
                "band_low_hz",
                "band_high_hz",
                "noise_seed",
                "signal_duration_s",
            )
        },  # fmt: skip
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

# Scene keys that the scene sets itself (from [bedrock]; with the prefix "x_", from
# [bedrock_x]), not the user in [soil].
SOIL_FROM_BEDROCK = (
    "excitation_kind", "amplitude", "frequency_hz", "ramp_cycles", "record_file", "record_scale",
    "record_start_s", "record_end_s", "record_pad", "record_taper_s", "record_baseline", "band_low_hz",
    "band_high_hz", "noise_seed",
    "signal_duration_s",
)  # fmt: skip
# A broadband kind's amplitude is an acceleration (white noise: RMS, sweep: peak) [m/s2]; these
# defaults stay well below g, so that no grain lifts off (a small-strain test).
BROADBAND_AMPLITUDE_M_S2 = {"white_noise": 0.5, "sweep": 1.0}


def core_tables():
    """The FMUs' parameter tables (imported lazily: the cores load numba)."""
    from frame_fmu.config import PARAMETERS as FRAME_PARAMETERS
    from soil_fmu.config import PARAMETERS as SOIL_PARAMETERS
    from soil_fmu.config import X_PREFIX

    from_scene = SOIL_FROM_BEDROCK + tuple(X_PREFIX + k for k in SOIL_FROM_BEDROCK)
    soil = tuple(p for p in SOIL_PARAMETERS if p.name not in from_scene)
    return soil, FRAME_PARAMETERS


def check_params(section: str, table, values: dict) -> dict:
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


def scene_key_of(param: str) -> str | None:
    """The scene key a soil parameter came from where the scene sets it from [bedrock] or
    [bedrock_x] ('x_record_file' -> 'bedrock_x.record_file'), else None."""
    from soil_fmu.config import X_PREFIX

    table, key = ("bedrock_x", param[len(X_PREFIX) :]) if param.startswith(X_PREFIX) else ("bedrock", param)
    if key not in SOIL_FROM_BEDROCK:
        return None
    return f"{table}.{'kind' if key == 'excitation_kind' else key}"


def validate_with_core(section: str, build, params: dict):
    """Run the core's config over the scene's parameters: its range checks, its message; the
    config it built. A message about a soil parameter the scene set from [bedrock] or
    [bedrock_x] names the key the user wrote there."""
    try:
        return build(params)
    except ConfigError as err:
        text = str(err)
        first = text.split(" ", 1)[0]
        key = scene_key_of(first) if section == "soil" else None
        if key is not None:
            raise SceneError(key + text[len(first) :]) from None
        raise SceneError(f"{section}: {err}") from None


def check_table(path: str, table, schema: dict) -> dict:
    """A master table's keys against its schema, each value checked (refused naming the key path)."""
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


# Which [bedrock] keys each kind reads; any other given key is refused (it would be ignored).
KIND_KEYS = {
    "displacement": ("amplitude", "frequency_hz", "ramp_cycles"),
    "velocity": ("amplitude", "frequency_hz", "ramp_cycles"),
    "acceleration": ("amplitude", "frequency_hz", "ramp_cycles"),
    "record": (
        "record_file",
        "record_scale",
        "record_start_s",
        "record_end_s",
        "record_pad",
        "record_taper_s",
        "record_baseline",
    ),
    "white_noise": ("amplitude", "band_low_hz", "band_high_hz", "noise_seed", "signal_duration_s"),
    "sweep": ("amplitude", "band_low_hz", "band_high_hz", "signal_duration_s"),
    "none": (),
}


def check_keys_of_kind(given: dict, table: str = "bedrock") -> None:
    """Refuse a [bedrock] (or [bedrock_x]) key its kind does not read (``frequency_hz`` with
    white noise, a band with a displacement): every key a scene gives is used or refused."""
    kind = given.get("kind", "displacement")
    used = KIND_KEYS[kind]
    for key in given:
        if key != "kind" and key not in used:
            reads = f"it reads only {', '.join(used)}" if used else "it reads no other key"
            raise SceneError(f"{table}.{key} is not allowed with kind = {kind!r}: {reads}")
