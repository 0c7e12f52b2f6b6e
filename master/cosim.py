"""The stepping loop: soil surface acceleration -> frame base acceleration.

Communication times come from an integer counter, t_k = t0 + k h. Gauss-Seidel (the
default): the soil steps [t_k, t_k+1] first and the frame steps the same interval with
the fresh surface acceleration (the soil's mean over that interval). Jacobi: both step
from the values at t_k, the frame using the soil output of the previous step.

``run_cosim`` knows the FMUs only through FMI (master.component). ``run_monolithic``
runs the FMUs' own Python classes in-process, without FMI, on the same h and order: the
reference that measures what the co-simulation layer costs and changes.
"""

import sys
import time
from contextlib import ExitStack
from dataclasses import dataclass, field

import numpy as np

from .bedrock import Bedrock
from .build import FRAME, SOIL, ensure_fmu
from .component import Component, FmuStepError
from .scene import Plan


@dataclass
class Result:
    plan: Plan
    time_s: np.ndarray
    signals: dict[str, np.ndarray]
    complete: bool = True
    message: str = ""
    wall_s: float = 0.0
    instantiated: list[str] = field(default_factory=list)
    info: dict = field(default_factory=dict)


class Progress:
    """Simulated time and ETA on one line of stderr (only when it is a terminal or forced)."""

    def __init__(self, total_s: float, enabled: bool):
        self.total, self.enabled, self.t0, self.last = total_s, enabled, time.perf_counter(), 0.0

    def __call__(self, t_s: float) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self.last < 0.25 and t_s < self.total:
            return
        self.last = now
        frac = min(1.0, t_s / self.total)
        el = now - self.t0
        eta = el / frac - el if frac > 0 else float("nan")
        bar = "#" * int(30 * frac)
        sys.stderr.write(
            f"\r[{bar:<30}] t = {t_s:8.4f} / {self.total:.4f} s  elapsed {el:6.1f} s  ETA {eta:6.1f} s"
        )
        if frac >= 1.0:
            sys.stderr.write("\n")
        sys.stderr.flush()


class _Loop:
    """Shared by both modes: the order, the integer time grid and the recording."""

    def __init__(self, plan: Plan, progress: bool):
        self.plan = plan
        self.n = plan.n_steps
        self.every = plan.output_interval_steps
        n_rec = self.n // self.every + 1
        self.time = np.zeros(n_rec)
        self.data = {s: np.zeros(n_rec) for s in plan.signals}
        self.rec = 0
        self.progress = Progress(plan.n_steps * plan.step_s, progress)

    def record(self, t: float, values: dict) -> None:
        self.time[self.rec] = t
        for s in self.plan.signals:
            self.data[s][self.rec] = values[s]
        self.rec += 1

    def run(self, soil_step, soil_get, frame_step, frame_get):
        """soil_step(t, h) / frame_step(t, h, a_base) advance; *_get() -> dict of signals."""
        plan, h = self.plan, self.plan.step_s
        bedrock = Bedrock(plan.bedrock) if soil_step is None else None
        values = {}
        if soil_get:
            values.update(soil_get())
        if frame_get:
            values.update(frame_get())
        values.setdefault("bedrock_acceleration", 0.0)
        self.record(0.0, values)
        a_prev = values.get("surface_acceleration", 0.0)
        for k in range(self.n):
            t = k * h  # t_k = t0 + k h, t0 = 0
            if soil_step is not None:
                soil_step(t, h)
                values.update(soil_get())
                a_new = values["surface_acceleration"]
            else:
                a_new = bedrock.mean_acceleration(t, t + h)
                values["bedrock_acceleration"] = a_new
            if frame_step is not None:
                a_base = a_new if (plan.order == "gauss-seidel" or soil_step is None) else a_prev
                frame_step(t, h, a_base)
                values.update(frame_get())
            a_prev = a_new
            if (k + 1) % self.every == 0:
                self.record((k + 1) * h, values)
            self.progress((k + 1) * h)

    def result(self, **kw) -> Result:
        n = self.rec
        return Result(self.plan, self.time[:n].copy(), {s: v[:n].copy() for s, v in self.data.items()}, **kw)


def run_cosim(plan: Plan, progress: bool = False, fmu_dir=None) -> Result:
    """Run the plan through the FMUs with fmpy. Only the FMUs the plan needs are built and
    instantiated; an FMU failure ends the run with the results so far, marked incomplete."""
    loop = _Loop(plan, progress)
    t_wall = time.perf_counter()
    soil_sig = [s for s in plan.signals if s in _soil_names()] if plan.soil is not None else []
    frame_sig = [s for s in plan.signals if s not in _soil_names()] if plan.structure is not None else []
    names = []
    info = {}
    with ExitStack() as stack:
        soil = frame = None
        try:
            if plan.soil is not None:
                path = ensure_fmu(SOIL, **({"fmu_dir": fmu_dir} if fmu_dir else {}))
                soil = stack.enter_context(Component(path, "soil", plan.soil_parameters()))
                names.append("SoilDeposit")
                info.update(
                    zip(
                        ("dem_dt_s", "dem_stability_limit_s", "settled_height_m", "n_grains"),
                        soil.get(["dt_used_s", "stability_limit_s", "settled_height_m"])
                        + [float(soil._fmu.getInteger(soil.vr(["grains_total"]))[0])],
                        strict=True,
                    )
                )
                info["mass_model"] = plan.soil.get("mass_model", "sphere")
            if plan.structure is not None:
                path = ensure_fmu(FRAME, **({"fmu_dir": fmu_dir} if fmu_dir else {}))
                frame = stack.enter_context(Component(path, "frame", plan.structure))
                names.append("CrackedFrame")
                info["frequencies_hz"] = frame.get([f"frequency_mode{j}_hz" for j in range(1, 5)])
        except FmuStepError as err:
            return Result(plan, np.zeros(0), {}, complete=False, message=str(err), instantiated=names)
        soil_vr = soil.vr(soil_sig + ["surface_acceleration"]) if soil else None
        soil_keys = soil_sig + ["surface_acceleration"]
        frame_vr = frame.vr(frame_sig) if frame else None
        base_vr = frame.vr(["base_acceleration"]) if frame else None

        def soil_get():
            return dict(zip(soil_keys, soil.get_real(soil_vr), strict=True))

        def frame_get():
            return dict(zip(frame_sig, frame.get_real(frame_vr), strict=True))

        def frame_step(t, h, a):
            frame.set_real(base_vr, [a])
            frame.do_step(t, h)

        try:
            loop.run(
                soil.do_step if soil else None,
                soil_get if soil else None,
                frame_step if frame else None,
                frame_get if frame else None,
            )
        except FmuStepError as err:
            return loop.result(
                complete=False,
                message=str(err),
                wall_s=time.perf_counter() - t_wall,
                instantiated=names,
                info=info,
            )
    return loop.result(wall_s=time.perf_counter() - t_wall, instantiated=names, info=info)


def _soil_names():
    from .scene import SOIL_SIGNALS

    return SOIL_SIGNALS


def run_monolithic(plan: Plan, progress: bool = False) -> Result:
    """The same physics in-process (the FMUs' Python classes driven directly, no FMI)."""
    loop = _Loop(plan, progress)
    t_wall = time.perf_counter()
    soil = frame = None
    if plan.soil is not None:
        from soil_fmu.slave import SoilDeposit

        soil = SoilDeposit(instance_name="soil")
        for k, v in plan.soil_parameters().items():
            setattr(soil, k, v)
        soil.exit_initialization_mode()
    if plan.structure is not None:
        from frame_fmu.slave import CrackedFrame

        frame = CrackedFrame(instance_name="frame")
        for k, v in plan.structure.items():
            setattr(frame, k, v)
        frame.exit_initialization_mode()
    for slave in (soil, frame):
        if slave is not None and slave.model is None:
            raise ValueError(slave.init_error)
    getters = {}
    for slave in (soil, frame):
        if slave is not None:
            for v in slave.vars.values():
                getters[v.name] = v.getter

    def soil_get():
        return {
            "surface_acceleration": soil.surface_acceleration,
            **{s: getters[s]() for s in plan.signals if s in _soil_names()},
        }

    def frame_get():
        return {s: getters[s]() for s in plan.signals if s not in _soil_names()}

    def frame_step(t, h, a):
        frame.base_acceleration = a
        if not frame.do_step(t, h):
            raise RuntimeError(frame.init_error or "frame step refused")

    def soil_step(t, h):
        if not soil.do_step(t, h):
            raise RuntimeError("soil step refused")

    loop.run(
        soil_step if soil else None,
        soil_get if soil else None,
        frame_step if frame else None,
        frame_get if frame else None,
    )
    return loop.result(wall_s=time.perf_counter() - t_wall)
