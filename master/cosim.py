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

    def run(self, soil_step, soil_get, frames):
        """soil_step(t, h) advances the soil, soil_get() -> dict of its signals; ``frames`` is a
        list of (step(t, h, a_base), get() -> dict), all driven by the same base signal."""
        plan, h = self.plan, self.plan.step_s
        t_loop = time.perf_counter()
        bedrock = Bedrock(plan.bedrock) if soil_step is None else None
        values = {"bedrock_acceleration": 0.0}
        if soil_get:
            values.update(soil_get())
        for _, get in frames:
            values.update(get())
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
            a_base = a_new if (plan.order == "gauss-seidel" or soil_step is None) else a_prev
            for step, get in frames:
                step(t, h, a_base)
                values.update(get())
            a_prev = a_new
            if (k + 1) % self.every == 0:
                self.record((k + 1) * h, values)
            self.progress((k + 1) * h)
        self.loop_s = time.perf_counter() - t_loop

    def result(self, **kw) -> Result:
        kw.setdefault("info", {})["loop_s"] = getattr(self, "loop_s", float("nan"))
        n = self.rec
        return Result(self.plan, self.time[:n].copy(), {s: v[:n].copy() for s, v in self.data.items()}, **kw)


def _split(label: str, signals) -> list[tuple[str, str]]:
    """(recorded name, FMU variable name) of the frame signals that belong to ``label``."""
    prefix = f"{label}/" if label else ""
    out = []
    for s in signals:
        if s in _soil_names() or s == "bedrock_acceleration":
            continue
        if label and s.startswith(prefix):
            out.append((s, s[len(prefix) :]))
        elif not label and "/" not in s:
            out.append((s, s))
    return out


def run_cosim(plan: Plan, progress: bool = False, fmu_dir=None) -> Result:
    """Run the plan through the FMUs with fmpy. Only the FMUs the plan needs are built and
    instantiated; an FMU failure ends the run with the results so far, marked incomplete."""
    loop = _Loop(plan, progress)
    t_wall = time.perf_counter()
    soil_sig = [s for s in plan.signals if s in _soil_names()] if plan.soil is not None else []
    names = []
    info = {}
    where = {"fmu_dir": fmu_dir} if fmu_dir else {}
    # Build what is missing before any FMU runs in this process (see master.build.build_fmu).
    if plan.soil is not None:
        ensure_fmu(SOIL, **where)
    if plan.structures:
        ensure_fmu(FRAME, **where)
    with ExitStack() as stack:
        soil = None
        frames = []
        try:
            if plan.soil is not None:
                soil = stack.enter_context(
                    Component(ensure_fmu(SOIL, **where), "soil", plan.soil_parameters())
                )
                names.append("SoilDeposit")
                dem = soil.get(["dt_used_s", "stability_limit_s", "settled_height_m"])
                info.update(
                    dem_dt_s=dem[0],
                    dem_stability_limit_s=dem[1],
                    settled_height_m=dem[2],
                    n_grains=int(soil._fmu.getInteger(soil.vr(["grains_total"]))[0]),
                    mass_model=plan.soil.get("mass_model", "sphere"),
                )
            for label, params in plan.structures.items():
                inst = f"frame[{label}]" if label else "frame"
                frame = stack.enter_context(Component(ensure_fmu(FRAME, **where), inst, params))
                names.append("CrackedFrame")
                freqs = frame.get([f"frequency_mode{j}_hz" for j in range(1, 5)])
                info.setdefault("frequencies_hz", {})[label or "structure"] = freqs
                frames.append((frame, _split(label, plan.signals)))
        except FmuStepError as err:
            return Result(plan, np.zeros(0), {}, complete=False, message=str(err), instantiated=names)
        soil_keys = soil_sig + ["surface_acceleration"]
        soil_vr = soil.vr(soil_keys) if soil else None

        def soil_get():
            return dict(zip(soil_keys, soil.get_real(soil_vr), strict=True))

        def make(frame, pairs):
            vr_out = frame.vr([v for _, v in pairs])
            vr_in = frame.vr(["base_acceleration"])
            keys = [k for k, _ in pairs]

            def step(t, h, a):
                frame.set_real(vr_in, [a])
                frame.do_step(t, h)

            def get():
                return dict(zip(keys, frame.get_real(vr_out), strict=True))

            return step, get

        try:
            loop.run(
                soil.do_step if soil else None,
                soil_get if soil else None,
                [make(f, pairs) for f, pairs in frames],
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
    soil = None
    if plan.soil is not None:
        from soil_fmu.slave import SoilDeposit

        soil = SoilDeposit(instance_name="soil")
        for k, v in plan.soil_parameters().items():
            setattr(soil, k, v)
        soil.exit_initialization_mode()
        if soil.model is None:
            raise ValueError(soil.init_error)
    frames = []
    from frame_fmu.slave import CrackedFrame

    for label, params in plan.structures.items():
        frame = CrackedFrame(instance_name="frame")
        for k, v in params.items():
            setattr(frame, k, v)
        frame.exit_initialization_mode()
        if frame.model is None:
            raise ValueError(frame.init_error)
        getters = {v.name: v.getter for v in frame.vars.values()}
        pairs = _split(label, plan.signals)

        def step(t, h, a, frame=frame):
            frame.base_acceleration = a
            if not frame.do_step(t, h):
                raise RuntimeError(frame.log_queue[-1].msg if frame.log_queue else "frame step refused")

        def get(pairs=pairs, getters=getters):
            return {k: getters[v]() for k, v in pairs}

        frames.append((step, get))
    soil_getters = {v.name: v.getter for v in soil.vars.values()} if soil else {}

    def soil_get():
        return {
            "surface_acceleration": soil.surface_acceleration,
            **{s: soil_getters[s]() for s in plan.signals if s in _soil_names()},
        }

    def soil_step(t, h):
        if not soil.do_step(t, h):
            raise RuntimeError(soil.log_queue[-1].msg if soil.log_queue else "soil step refused")

    loop.run(soil_step if soil else None, soil_get if soil else None, frames)
    info = {"grain_steps": soil.model.grain_steps} if soil else {}
    return loop.result(wall_s=time.perf_counter() - t_wall, info=info)
