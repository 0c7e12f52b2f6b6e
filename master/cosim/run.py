"""``run_cosim``: a plan through the FMUs with fmpy, soil surface acceleration -> frame base.

It knows the FMUs only through FMI (:mod:`master.cosim.component`) and steps them with the
loop the monolithic reference (:mod:`master.cosim.monolithic`) shares (:mod:`master.cosim.loop`).
"""

import sys
import time
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from master.analysis.deposit import describe_deposit, unpack_deposit
from master.fmu.build import FRAME, SOIL, ensure_fmu, fmu_path, is_stale
from sandframe_common.errors import ConfigError

from . import checkpoint as ckpt
from .component import Component, FmuStepError
from .interrupt import Interrupt
from .loop import Loop, Result, frame_signals_of
from .progress import phase
from .scene import Plan, is_soil_signal


def run_cosim(
    plan: Plan,
    progress=False,
    fmu_dir=None,
    checkpoint: tuple | None = None,
    resume: dict | None = None,
    fmus: dict[str, str] | None = None,
) -> Result:
    """Run the plan through the FMUs with fmpy. Only the FMUs the plan needs are built and
    instantiated; an FMU failure, a non-finite signal or Ctrl-C ends the run with the results
    so far, marked incomplete. ``checkpoint``: (every_steps, run_dir[, keep]) writes the FMUs'
    states and the recording there, keeping the newest ``keep`` checkpoints (default 3;
    master.cosim.checkpoint); ``resume``: a checkpoint read back, to go on from. ``progress``:
    True (stderr), False, or a callable ``report(t_s, total_s)`` (start-up phases then silent)."""
    text = progress is True  # start-up phases and the deposit line on stderr
    t_wall = time.perf_counter()
    soil_sig = [s for s in plan.signals if is_soil_signal(s)] if plan.soil is not None else []
    names, info = [], {}
    where = {"fmu_dir": fmu_dir} if fmu_dir else {}

    def fmu(spec):
        return Path(fmus[spec.model_name]) if fmus else ensure_fmu(spec, **where)

    def failed(message, interrupted=False):
        return Result(plan, np.zeros(0), {}, complete=False, message=message, instantiated=names,
                      wall_s=time.perf_counter() - t_wall, info=info, interrupted=interrupted)  # fmt: skip

    t0 = 0.0 if plan.start_from is None else round(plan.start_from[1] / plan.step_s) * plan.step_s
    with ExitStack() as stack:
        soil, frames = None, []
        try:
            # Build what is missing before any FMU runs in this process (see master.fmu.build.build_fmu).
            with phase("building FMUs", text and not fmus and _needs_build(plan, where)):
                if plan.soil is not None:
                    fmu(SOIL)
                if plan.structures:
                    fmu(FRAME)
            if plan.soil is not None:
                with phase("starting the soil FMU (deposit from the cache, or settled now)", text):
                    soil = stack.enter_context(Component(fmu(SOIL), "soil", plan.soil_parameters(), t0))
                names.append("SoilDeposit")
                dem = soil.get(["dt_used_s", "stability_limit_s", "settled_height_m"])
                info.update(
                    dem_dt_s=dem[0],
                    dem_stability_limit_s=dem[1],
                    settled_height_m=dem[2],
                    n_grains=soil.get_integer(["grains_total"])[0],
                    mass_model=plan.soil.get("mass_model", "sphere"),
                    deposit=unpack_deposit(soil.get_string(["deposit_state"])[0]),
                    base_contact=soil.get_string(["base_contact_used"])[0],
                    fixed_grains=soil.get_integer(["fixed_grains_total"])[0],
                )
                if text:
                    sys.stderr.write(f"deposit: {describe_deposit(info['deposit'])}\n")
                if plan.n_probes:  # where the depth profile's points are
                    heights = [f"probe{k}_height_m" for k in range(1, plan.n_probes + 1)]
                    info["probe_heights_m"] = soil.get(heights)
                    info["surface_band_height_m"] = soil.get(["surface_band_height_m"])[0]
            for label, params in plan.structures.items():
                inst = f"frame[{label}]" if label else "frame"
                frame = stack.enter_context(Component(fmu(FRAME), inst, params, t0))
                names.append("CrackedFrame")
                modes = [v for v in frame.variables if v.startswith("frequency_mode")]
                info.setdefault("frequencies_hz", {})[label or "structure"] = frame.get(modes)
                if plan.horizontal:
                    sway = [v for v in frame.variables if v.startswith("frequency_sway_mode")]
                    info.setdefault("sway_frequencies_hz", {})[label or "structure"] = frame.get(sway)
                    heights = sorted((v for v in frame.variables if v.endswith(".height_m")),
                                     key=lambda v: int(v[4:v.index(".")]))  # fmt: skip
                    info.setdefault("node_heights_m", {})[label or "structure"] = frame.get(heights)
                frames.append((frame, frame_signals_of(plan, label, frame.outputs())))
        except FmuStepError as err:
            if Interrupt.requested:  # Ctrl-C while an FMU settled: it refused the call, for that reason
                return failed(f"{Interrupt.why()} while the FMUs started", interrupted=True)
            return failed(str(err))
        except KeyboardInterrupt:
            return failed(f"{Interrupt.why()} while the FMUs started", interrupted=True)
        signals = tuple(soil_sig) + tuple(s for s in ("bedrock_acceleration", "bedrock_acceleration_x")
                                          if plan.soil is None and s in plan.signals)  # fmt: skip
        signals += tuple(k for _, pairs in frames for k, _ in pairs)
        loop = Loop(plan, signals, progress)
        soil_keys = (
            soil_sig + ["surface_acceleration"] + (["surface_acceleration_x"] if plan.horizontal else [])
        )
        soil_keys = list(dict.fromkeys(soil_keys))
        soil_vr = soil.vr(soil_keys) if soil else None

        def soil_get():
            return dict(zip(soil_keys, soil.get_real(soil_vr), strict=True))

        def make(frame, pairs):
            vr_out = frame.vr([v for _, v in pairs])
            # soil x -> frame x where the base moves horizontally; else the vertical input alone
            vr_in = frame.vr(
                ["base_acceleration", "base_acceleration_x"] if plan.horizontal else ["base_acceleration"]
            )
            keys = [k for k, _ in pairs]

            def step(t, h, a, a_x):
                frame.set_real(vr_in, [a, a_x] if plan.horizontal else [a], t)
                frame.do_step(t, h)

            def get():
                return dict(zip(keys, frame.get_real(vr_out), strict=True))

            return step, get

        components = ([soil] if soil else []) + [f for f, _ in frames]
        if plan.start_from is not None:  # a fork: the soil from a saved state, structures from rest
            run_dir, t_fork = plan.start_from
            fork = ckpt.read(run_dir, t_fork, plan.step_s)
            blob = fork["fmus"].get("soil")
            if soil is None or blob is None:
                raise ConfigError(f"run.start_from: {fork['path']} holds no soil state for this scene's soil")
            soil.set_state_bytes(blob)
            loop = Loop(plan, signals, progress, k0=round(fork["t_s"] / plan.step_s))
            info["start_from"] = {"checkpoint": fork["path"], "t_s": fork["t_s"]}
        if resume is not None:
            for comp in components:
                blob = resume["fmus"].get(comp.name)
                if blob is None:
                    raise ConfigError(f"resume: the checkpoint has no state for FMU instance {comp.name!r}")
                try:
                    comp.set_state_bytes(blob)
                except FmuStepError as err:  # a damaged state: the resume takes the checkpoint before
                    raise ckpt.StateRefused(
                        resume["path"], comp.name, "; ".join(err.log) or str(err)
                    ) from None
            loop.restore(resume["loop"])
            info["resumed_from_t_s"] = resume["t_s"]
        save = None
        if checkpoint is not None:
            every, run_dir, keep = (*checkpoint, 3)[:3]
            written = {"rec": loop.rec}  # samples already in recording segments (a resume's too)

            def save(k, loop_state):
                segment = loop.recording(written["rec"], loop_state["rec"])
                ckpt.write(
                    run_dir, k, k * plan.step_s, loop_state, {c.name: c.state_bytes() for c in components},
                    segment=(written["rec"], segment), keep=keep,
                )  # fmt: skip
                written["rec"] = loop_state["rec"]

            save = (every, save)
        t_loop = time.perf_counter()
        info["startup_wall_s"] = t_loop - t_wall  # building, instantiation, the deposit
        try:
            complete, message, interrupted = loop.run(
                soil.do_step if soil else None,
                soil_get if soil else None,
                [make(f, pairs) for f, pairs in frames],
                checkpoint=save,
            )
        except FmuStepError as err:
            complete, message, interrupted = False, str(err), Interrupt.requested
            if interrupted:  # the second Ctrl-C stopped the step itself; the FMU undid it
                at = "" if err.time_s is None else f" at t = {err.time_s:.6g} s"
                message = f"{Interrupt.why()} within the step{at} (the FMUs undid it)"
        info["stepping_wall_s"] = time.perf_counter() - t_loop
        return loop.result(complete, message, interrupted, wall_s=time.perf_counter() - t_wall,
                           instantiated=names, info=info)  # fmt: skip


def _needs_build(plan: Plan, where: dict) -> bool:
    specs = ([SOIL] if plan.soil is not None else []) + ([FRAME] if plan.structures else [])
    return any(is_stale(s, fmu_path(s, **({"fmu_dir": where["fmu_dir"]} if where else {}))) for s in specs)
