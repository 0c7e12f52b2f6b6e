"""The stepping loop: soil surface acceleration -> frame base acceleration.

Communication times come from an integer counter, t_k = t0 + k h. Gauss-Seidel (the
default): the soil steps [t_k, t_k+1] first and the frame steps the same interval with
the fresh surface acceleration (the soil's mean over that interval). Jacobi: both step
from the values at t_k, the frame using the soil output of the previous step.

``run_cosim`` knows the FMUs only through FMI (master.component). The monolithic reference
(master.monolithic) runs the same loop over the physics cores in-process.

A run ends early, with what it computed so far and ``complete = False``, when an FMU refuses
a step, when a signal becomes non-finite (the message names the first one and its time), or
when the user presses Ctrl-C (:func:`interruptible`: the loop stops at the next step boundary;
a second Ctrl-C interrupts the step itself, which the FMUs undo).
"""

import math
import signal
import sys
import threading
import time
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .bedrock import Bedrock
from .build import FRAME, SOIL, ensure_fmu
from .component import Component, FmuStepError
from .scene import Plan, is_soil_signal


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
    interrupted: bool = False


class Interrupt:
    """Ctrl-C state of the current run: ``requested`` after the first Ctrl-C, ``stepping``
    while the loop steps (then the loop stops at the next step boundary)."""

    requested = False
    stepping = False


@contextmanager
def interruptible(announce=True):
    """SIGINT handling for a run: during set-up Ctrl-C raises KeyboardInterrupt at once (there
    is nothing to save yet; inside an FMU that settles it comes back as a refused call); while
    stepping, the first Ctrl-C asks the loop to stop at the next step boundary and a second
    raises KeyboardInterrupt. Only in the main thread."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    Interrupt.requested = Interrupt.stepping = False

    def handler(signum, frame):
        first = not Interrupt.requested
        Interrupt.requested = True
        if Interrupt.stepping and first:
            if announce:
                sys.stderr.write(
                    "\nsandframe: stopping at the next step boundary (Ctrl-C again to stop now)\n"
                )
            return
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        Interrupt.requested = Interrupt.stepping = False


class Progress:
    """Simulated time and ETA on stderr: a live bar on a terminal, a line every ``every_s``
    seconds otherwise (log files get no carriage-return frames). Its clock starts with the
    stepping loop, so FMU start-up (settling, compiling) is reported apart."""

    def __init__(self, total_s: float, enabled: bool, stream=None, every_s: float = 5.0):
        self.stream = stream or sys.stderr
        self.total, self.enabled = total_s, enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.every = 0.25 if self.tty else every_s
        self.t0 = self.last = time.perf_counter()

    def start(self) -> None:
        self.t0 = self.last = time.perf_counter()

    def __call__(self, t_s: float) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        done = t_s >= self.total
        if now - self.last < self.every and not done:
            return
        self.last = now
        frac = min(1.0, t_s / self.total)
        el = now - self.t0
        eta = el / frac - el if frac > 0 else float("nan")
        text = f"t = {t_s:8.4f} / {self.total:.4f} s  elapsed {el:6.1f} s  ETA {eta:6.1f} s"
        if self.tty:
            bar = "#" * int(30 * frac)
            self.stream.write(f"\r[{bar:<30}] {text}" + ("\n" if done else ""))
        else:
            self.stream.write(f"{100 * frac:5.1f} %  {text}\n")
        self.stream.flush()


def phase(message: str, enabled: bool):
    """Print a start-up phase and, on leaving, how long it took."""

    @contextmanager
    def _phase():
        t0 = time.perf_counter()
        if enabled:
            sys.stderr.write(f"{message} ...\n")
            sys.stderr.flush()
        yield
        if enabled:
            sys.stderr.write(f"{message}: done in {time.perf_counter() - t0:.1f} s\n")
            sys.stderr.flush()

    return _phase()


class Loop:
    """Shared by both modes: the order, the integer time grid, the checks and the recording."""

    def __init__(self, plan: Plan, signals: tuple[str, ...], progress: bool, k0: int = 0):
        self.plan = plan
        self.signals = signals
        self.k0 = k0  # first step (a fork from a saved state starts at its step)
        self.n = plan.n_steps
        self.every = plan.output_interval_steps
        n_rec = self.n // self.every + 1
        self.time = np.zeros(n_rec)
        self.data = {s: np.zeros(n_rec) for s in signals}
        self.rec = 0
        self.progress = Progress((k0 + plan.n_steps) * plan.step_s, progress)
        self.loop_s = float("nan")

    def record(self, t: float, values: dict) -> None:
        self.time[self.rec] = t
        for s in self.signals:
            self.data[s][self.rec] = values[s]
        self.rec += 1

    @staticmethod
    def first_non_finite(values: dict) -> str | None:
        for name, v in values.items():
            if not math.isfinite(v):
                return name
        return None

    # -- checkpoints: the loop's own state (the FMUs' states are saved by the caller) ------------
    def state(self, k: int, values: dict, a_prev: float) -> dict:
        arrays = {"time": self.time[: self.rec].copy()}
        arrays.update({f"signal/{s}": v[: self.rec].copy() for s, v in self.data.items()})
        return {"k": k, "values": dict(values), "a_prev": a_prev, "arrays": arrays}

    def restore(self, state: dict) -> None:
        n = state["arrays"]["time"].size
        self.time[:n] = state["arrays"]["time"]
        for s in self.signals:
            self.data[s][:n] = state["arrays"][f"signal/{s}"]
        self.rec = n
        self._resume = state

    def run(self, soil_step, soil_get, frames, checkpoint=None) -> tuple[bool, str, bool]:
        """soil_step(t, h) advances the soil, soil_get() -> dict of its signals; ``frames`` is a
        list of (step(t, h, a_base), get() -> dict), all driven by the same base signal.
        ``checkpoint``: (every_steps, save(k, loop_state)) called after every that many steps.
        After :meth:`restore` the loop continues from the checkpoint's step.

        Returns (complete, message, interrupted)."""
        plan, h = self.plan, self.plan.step_s
        self.progress.start()
        t_loop = time.perf_counter()
        bedrock = Bedrock(plan.bedrock) if soil_step is None else None
        resume = getattr(self, "_resume", None)
        if resume is None:
            values = {"bedrock_acceleration": 0.0}
            if soil_get:
                values.update(soil_get())
            for _, get in frames:
                values.update(get())
            self.record(self.k0 * h, values)
            a_prev, k0 = values.get("surface_acceleration", 0.0), self.k0
        else:
            values, a_prev, k0 = dict(resume["values"]), resume["a_prev"], resume["k"]
        Interrupt.stepping = True
        k = k0
        try:
            for k in range(k0, self.k0 + self.n):
                if Interrupt.requested:
                    return False, self._stopped(k, "interrupted by the user (Ctrl-C)"), True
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
                bad = self.first_non_finite(values)
                if bad is not None:
                    return (
                        False,
                        f"signal {bad} = {values[bad]!r} is not finite at t = {(k + 1) * h:.6g} s",
                        False,
                    )
                a_prev = a_new
                if (k + 1 - self.k0) % self.every == 0:
                    self.record((k + 1) * h, values)
                if checkpoint is not None and (k + 1) % checkpoint[0] == 0 and k + 1 < self.k0 + self.n:
                    checkpoint[1](k + 1, self.state(k + 1, values, a_prev))
                self.progress((k + 1) * h)
        except KeyboardInterrupt:
            return False, self._stopped(k, "interrupted by the user (Ctrl-C, inside a step)"), True
        finally:
            Interrupt.stepping = False
            self.loop_s = time.perf_counter() - t_loop
        return True, "", False

    def _stopped(self, k: int, why: str) -> str:
        return f"{why} at t = {k * self.plan.step_s:.6g} s of {self.n * self.plan.step_s:.6g} s"

    def result(self, complete=True, message="", interrupted=False, **kw) -> Result:
        kw.setdefault("info", {})["loop_s"] = self.loop_s
        n = self.rec
        return Result(
            self.plan,
            self.time[:n].copy(),
            {s: v[:n].copy() for s, v in self.data.items()},
            complete=complete,
            message=message,
            interrupted=interrupted,
            **kw,
        )


def split_signals(label: str, signals) -> list[tuple[str, str]]:
    """(recorded name, FMU variable name) of the frame signals that belong to ``label``."""
    prefix = f"{label}/" if label else ""
    out = []
    for s in signals:
        if is_soil_signal(s) or s == "bedrock_acceleration":
            continue
        if label and s.startswith(prefix):
            out.append((s, s[len(prefix) :]))
        elif not label and "/" not in s:
            out.append((s, s))
    return out


def frame_signals_of(plan: Plan, label: str, outputs: list[str]) -> list[tuple[str, str]]:
    """The frame signals to record for one structure: the scene's choice, or (by default) every
    output of the FMU as its modelDescription lists them (any number of output nodes)."""
    prefix = f"{label}/" if label else ""
    if plan.signals_are_default:
        return [(prefix + name, name) for name in outputs]
    pairs = split_signals(label, plan.signals)
    missing = [v for _, v in pairs if v not in outputs]
    if missing:
        raise ValueError(
            f"outputs.signals asks for {missing[0]!r}, which the frame FMU does not have; "
            f"its outputs: {', '.join(outputs)}"
        )
    return pairs


def run_cosim(
    plan: Plan,
    progress: bool = False,
    fmu_dir=None,
    checkpoint: tuple | None = None,
    resume: dict | None = None,
    fmus: dict[str, str] | None = None,
) -> Result:
    """Run the plan through the FMUs with fmpy. Only the FMUs the plan needs are built and
    instantiated; an FMU failure, a non-finite signal or Ctrl-C ends the run with the results
    so far, marked incomplete. ``checkpoint``: (every_steps, run_dir) writes the FMUs' states
    and the recording there (master.checkpoint); ``resume``: a checkpoint read back, to go on
    from."""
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
            # Build what is missing before any FMU runs in this process (see master.build.build_fmu).
            with phase("building FMUs", progress and not fmus and _needs_build(plan, where)):
                if plan.soil is not None:
                    fmu(SOIL)
                if plan.structures:
                    fmu(FRAME)
            if plan.soil is not None:
                with phase("starting the soil FMU (deposit from the cache, or settled now)", progress):
                    soil = stack.enter_context(Component(fmu(SOIL), "soil", plan.soil_parameters(), t0))
                names.append("SoilDeposit")
                dem = soil.get(["dt_used_s", "stability_limit_s", "settled_height_m"])
                info.update(
                    dem_dt_s=dem[0],
                    dem_stability_limit_s=dem[1],
                    settled_height_m=dem[2],
                    n_grains=int(soil._fmu.getInteger(soil.vr(["grains_total"]))[0]),
                    mass_model=plan.soil.get("mass_model", "sphere"),
                )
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
                frames.append((frame, frame_signals_of(plan, label, frame.outputs())))
        except FmuStepError as err:
            if Interrupt.requested:  # Ctrl-C while an FMU settled: it refused the call
                return failed(
                    f"interrupted by the user (Ctrl-C) while the FMUs started: {err}", interrupted=True
                )
            return failed(str(err))
        except KeyboardInterrupt:
            return failed("interrupted by the user (Ctrl-C) while the FMUs started", interrupted=True)
        signals = tuple(soil_sig) + (("bedrock_acceleration",) if plan.soil is None and
                                      "bedrock_acceleration" in plan.signals else ())  # fmt: skip
        signals += tuple(k for _, pairs in frames for k, _ in pairs)
        loop = Loop(plan, signals, progress)
        soil_keys = soil_sig + ["surface_acceleration"]
        soil_vr = soil.vr(soil_keys) if soil else None

        def soil_get():
            return dict(zip(soil_keys, soil.get_real(soil_vr), strict=True))

        def make(frame, pairs):
            vr_out = frame.vr([v for _, v in pairs])
            vr_in = frame.vr(["base_acceleration"])
            keys = [k for k, _ in pairs]

            def step(t, h, a):
                frame.set_real(vr_in, [a], t)
                frame.do_step(t, h)

            def get():
                return dict(zip(keys, frame.get_real(vr_out), strict=True))

            return step, get

        components = ([soil] if soil else []) + [f for f, _ in frames]
        if plan.start_from is not None:  # a fork: the soil from a saved state, structures from rest
            from . import checkpoint as ckpt

            run_dir, t_fork = plan.start_from
            fork = ckpt.read(run_dir, t_fork, plan.step_s)
            blob = fork["fmus"].get("soil")
            if soil is None or blob is None:
                raise ValueError(f"run.start_from: {fork['path']} holds no soil state for this scene's soil")
            soil.set_state_bytes(blob)
            loop = Loop(plan, signals, progress, k0=fork["k"])
            info["start_from"] = {"checkpoint": fork["path"], "t_s": fork["t_s"]}
        if resume is not None:
            for comp in components:
                blob = resume["fmus"].get(comp.name)
                if blob is None:
                    raise ValueError(f"resume: the checkpoint has no state for FMU instance {comp.name!r}")
                comp.set_state_bytes(blob)
            loop.restore(resume["loop"])
            info["resumed_from_t_s"] = resume["t_s"]
        save = None
        if checkpoint is not None:
            from . import checkpoint as ckpt

            every, run_dir = checkpoint

            def save(k, loop_state):
                ckpt.write(
                    run_dir, k, k * plan.step_s, loop_state, {c.name: c.state_bytes() for c in components}
                )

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
        info["stepping_wall_s"] = time.perf_counter() - t_loop
        return loop.result(complete, message, interrupted, wall_s=time.perf_counter() - t_wall,
                           instantiated=names, info=info)  # fmt: skip


def _needs_build(plan: Plan, where: dict) -> bool:
    from .build import fmu_path, is_stale

    specs = ([SOIL] if plan.soil is not None else []) + ([FRAME] if plan.structures else [])
    return any(is_stale(s, fmu_path(s, **({"fmu_dir": where["fmu_dir"]} if where else {}))) for s in specs)
