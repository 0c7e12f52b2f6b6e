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

from .checks import MAX_RECORDING_BYTES
from .files import SCENE_DIR, key_defaults, load, plan_from_dict, read_tables, resolve, shipped_scenes
from .plan import (
    BEDROCK_SIGNALS,
    Plan,
    frame_outputs,
    is_soil_signal,
    is_sway_output,
    probe_signals,
    soil_outputs,
)
from .schema import BROADBAND_AMPLITUDE_M_S2, KEY_DOCS, SCHEMA, SceneError, check_params, core_tables

__all__ = [
    "BEDROCK_SIGNALS", "BROADBAND_AMPLITUDE_M_S2", "KEY_DOCS", "MAX_RECORDING_BYTES", "SCENE_DIR", "SCHEMA",
    "Plan", "SceneError", "check_params", "core_tables", "frame_outputs", "is_soil_signal", "is_sway_output",
    "key_defaults", "load", "read_tables",
    "plan_from_dict", "probe_signals", "resolve", "shipped_scenes", "soil_outputs",
]  # fmt: skip
