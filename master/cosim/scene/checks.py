"""A plan checked as a whole before anything is built: a whole number of steps, a recording
that fits, work that can finish, a fork from a saved state of the same deposit, a record that
covers the run, the cores' range checks on every FMU's parameters; and the warnings a user
should read. The plan is taken as it is (duck-typed: :class:`.plan.Plan` calls these)."""

import math
import tomllib
from pathlib import Path

from sandframe_common.broadband import BROADBAND_KINDS, RECORD_KINDS
from sandframe_common.records import check_coverage, window_drift

from .schema import SceneError, check_params, core_tables, validate_with_core

# A run of more communication steps than this is refused before anything else is estimated (at a
# microsecond a step it is a quarter of an hour of stepping alone; a step count this large is
# almost always a step_s typed wrong).
MAX_COMMUNICATION_STEPS = 1e9
MAX_RECORDING_BYTES = 4 * 2**30  # the recording is held in memory: refuse what cannot fit


def check_work(plan, soil_config) -> None:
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


def check_fork(plan) -> None:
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
    theirs = check_params("soil", soil_table, saved or {})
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


def check_run(plan) -> tuple[str, ...]:
    """The run as a whole: a whole number of steps, a recording that records, the cores'
    range checks on every FMU's parameters; returns the warnings a user should read."""
    if plan.duration_s < plan.step_s:
        raise SceneError(
            f"run.duration_s = {plan.duration_s} is not allowed: expected >= run.step_s = {plan.step_s}"
        )
    steps = plan.duration_s / plan.step_s
    if steps > MAX_COMMUNICATION_STEPS:
        raise SceneError(
            f"run.step_s = {plan.step_s:g} s is not allowed: the run's {plan.duration_s:g} s would take "
            f"{steps:.3g} communication steps; expected at most {MAX_COMMUNICATION_STEPS:.0e} (a longer "
            "step_s, or a shorter run.duration_s)"
        )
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
    from frame_fmu.structure import build_chain
    from soil_fmu.config import SoilConfig

    from ..bedrock import Bedrock

    if plan.start_from is not None:
        if plan.soil is None:
            raise SceneError("run.start_from forks a saved soil state: the scene needs a [soil]")
        from ..checkpoint import find

        try:
            find(plan.start_from[0], plan.start_from[1], plan.step_s)
        except ValueError as err:
            raise SceneError(f"run.start_from: {err}") from None
        check_fork(plan)
    if plan.soil is None and plan.bedrock["kind"] == "none" and not plan.horizontal:
        raise SceneError(
            "bedrock.kind = 'none' is not allowed without [soil] and a moving [bedrock_x]: the structure "
            "would not move"
        )
    if plan.soil is not None:
        # The work first, from the deposit alone: a base motion is generated (white noise, a
        # sweep) or read (a record) only for a run that can be afforded (an hour of noise took
        # 36 s to generate before its run was refused).
        bare = {**plan.soil_parameters(), "excitation_kind": "none", "x_excitation_kind": "none"}
        check_work(plan, validate_with_core("soil", SoilConfig.from_parameters, bare))
        soil_config = validate_with_core("soil", SoilConfig.from_parameters, plan.soil_parameters())
    else:
        soil_config = None
        check_work(plan, None)
    try:
        # The base motion once: the soil config has read the record already; without soil the
        # bedrock twin reads and checks it.
        records = []
        if soil_config is not None:
            for name, exc in (("bedrock", soil_config.excitation), ("bedrock_x", soil_config.excitation_x)):
                if exc.kind in RECORD_KINDS:
                    records.append((name, exc.record_time_s, exc.record_pad))
        else:
            for name, spec in (("bedrock", plan.bedrock), ("bedrock_x", plan.bedrock_x)):
                if spec is None:
                    continue
                bedrock = Bedrock(spec, name)
                if bedrock.kind in RECORD_KINDS:
                    records.append((name, bedrock.t_rec, bedrock.pad))
        for name, t_rec, pad in records:  # the run's whole span, a fork's included: t_fork .. + duration
            t_fork = 0.0 if plan.start_from is None else round(plan.start_from[1] / plan.step_s) * plan.step_s
            check_coverage(t_rec, t_fork + plan.n_steps * plan.step_s, f"{name}.record_file", pad)
    except ValueError as err:
        raise SceneError(str(err)) from None
    frame_work = 0.0
    for label, params in plan.structures.items():
        section = f"structure ({label})" if label else "structure"
        config = validate_with_core(section, StructureConfig.from_parameters, params)
        substeps = validate_with_core(section, lambda c: c.substeps(plan.step_s), config)
        frame_work += float(substeps) * build_chain(config).n_dof * plan.n_steps
        if plan.horizontal and config.sway_refusal() is not None:
            raise SceneError(
                f"{section}: {config.sway_refusal()}; the scene moves the base horizontally ([bedrock_x]) "
                "and this structure cannot sway: use a crack of a/d <= 0.6, or drop [bedrock_x]"
            )
    check_structure_work(plan, frame_work)
    nyquist = 0.5 / plan.step_s
    warnings = []
    for name, b in (("bedrock", plan.bedrock), ("bedrock_x", plan.bedrock_x)):
        if b is None:
            continue
        if b["kind"] in BROADBAND_KINDS:
            check_band(plan, nyquist, b, name)
        if b["kind"] in ("displacement", "velocity", "acceleration"):
            f = float(b["frequency_hz"])
            if f > nyquist:
                warnings.append(
                    f"{name}.frequency_hz = {f:g} Hz is above the Nyquist frequency 1/(2 h) = {nyquist:g} Hz "
                    f"of run.step_s = {plan.step_s} s: the step-mean signals alias or vanish; "
                    f"use step_s < {0.5 / f:.3g} s"
                )
        if b["kind"] == "record" and float(b.get("record_start_s", 0.0)) > 0.0:
            warnings += window_warning(b, name)  # what the window does to the base state
    if soil_config is not None:
        dep = soil_config.deposit
        run_mu = min(layer.friction for layer in dep.layers)
        if dep.settle_friction > run_mu and soil_config.density_target is None:
            warnings.append(
                f"soil: the deposit settles with friction {dep.settle_friction:g} but is shaken with "
                f"{run_mu:g}: a packing held up by more friction than it has compacts when the run starts "
                "(measured on the paper's deposit, settled at 0.8 and shaken at 0.5: the surface sank 71 mm "
                "of 1.9 m in the first second); set settle_friction <= friction for a stable start"
            )
    return tuple(warnings)


def check_band(plan, nyquist: float, b: dict | None = None, name: str = "bedrock") -> None:
    """A broadband base motion ``b`` (default: [bedrock]; ``name`` its table) the run can carry:
    its band below the Nyquist frequency of the communication step (the structure and the
    recording see step means: a band above it reaches them as a fraction of the RMS asked), and
    at least 4 periods of its lowest frequency inside the run (a shorter run lies in the
    signal's start taper)."""
    b = plan.bedrock if b is None else b
    high, low = float(b["band_high_hz"]), float(b["band_low_hz"])
    if high > nyquist:
        raise SceneError(
            f"{name}.band_high_hz = {high:g} Hz is not allowed: expected at most the Nyquist frequency "
            f"1/(2 h) = {nyquist:g} Hz of run.step_s = {plan.step_s} s (the structure sees each step's mean: "
            f"a band above it would arrive as a fraction of the RMS asked); use step_s <= {0.5 / high:.3g} s "
            "or a lower band_high_hz"
        )
    span = min(float(b["signal_duration_s"]), plan.n_steps * plan.step_s)
    if span * low < 4.0:
        raise SceneError(
            f"run.duration_s = {plan.duration_s:g} s is not allowed with {name}.band_low_hz = {low:g} Hz: "
            f"expected at least 4 periods of the band's lowest frequency in the run ({4.0 / low:g} s; a "
            "shorter run lies in the signal's start taper and sees a fraction of its RMS)"
        )


def check_structure_work(plan, frame_work: float) -> None:
    """The structures' Newmark work (sub-steps x degrees of freedom), bounded like the soil's
    grain-steps: a run without soil is bounded too."""
    limit = float(plan.max_grain_steps)
    if frame_work > limit:
        raise SceneError(
            f"the run is not allowed: its structures need {frame_work:.3g} degree-of-freedom steps "
            f"(Newmark sub-steps x degrees of freedom); expected at most run.max_grain_steps = {limit:.3g} "
            "(a shorter run, a longer step_s, or raise run.max_grain_steps if you mean it)"
        )


def window_warning(b: dict, name: str = "bedrock") -> list[str]:
    """What a record window does to the base state, said where it matters: the base starts from
    rest at the window's start, so where the ground was moving then, the base's displacement
    drifts (-v0 t) far past the ground's own. Measured on the window as the run takes it (a
    taper does not remove that drift; the baseline correction does, mostly)."""
    taper, baseline = float(b.get("record_taper_s", 0.0)), bool(b.get("record_baseline", False))
    drift = window_drift(
        b["record_file"], f"{name}.record_file", float(b.get("record_scale", 1.0)),
        float(b["record_start_s"]), float(b.get("record_end_s", 0.0)), taper, baseline,
    )  # fmt: skip
    base, ground = drift["base_peak_displacement_m"], drift["ground_peak_displacement_m"]
    if base <= 3.0 * ground + 1e-3:
        return []
    fix = "" if baseline else f"; set {name}.record_baseline = true to remove most of the drift"
    return [
        f"{name}: the record window starts the base from rest at record_start_s = "
        f"{b['record_start_s']:g} s, where the ground moved at {drift['ground_velocity_at_start_m_s']:.3g} "
        f"m/s: integrated from rest, the base's displacement reaches {base:.3g} m where the ground's own "
        f"peaks at {ground:.3g} m{fix}"
    ]
