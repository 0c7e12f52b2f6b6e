"""The stepping loop shared by the co-simulation and the monolithic reference.

Communication times come from an integer counter, t_k = t0 + k h. Gauss-Seidel (the
default): the soil steps [t_k, t_k+1] first and the frame steps the same interval with
the fresh surface acceleration (the soil's mean over that interval). Jacobi: both step
from the values at t_k, the frame using the soil output of the previous step. Where the
base moves horizontally the frame takes the surface's horizontal acceleration too, the same
way (soil x -> frame x).

A run ends early, with what it computed so far and ``complete = False``, when an FMU refuses
a step, when a signal becomes non-finite (the message names the first one and its time), or
when the user presses Ctrl-C (:mod:`master.cosim.interrupt`).
"""

import math
import time
from dataclasses import dataclass, field

import numpy as np

from sandframe_common.errors import ConfigError

from .bedrock import Bedrock
from .interrupt import Interrupt
from .progress import Progress
from .scene import Plan, is_soil_signal, is_sway_output


@dataclass
class Result:
    """What a run produced: time grid, signals by name, completeness, message, wall time, info."""

    plan: Plan
    time_s: np.ndarray
    signals: dict[str, np.ndarray]
    complete: bool = True
    message: str = ""
    wall_s: float = 0.0
    instantiated: list[str] = field(default_factory=list)
    info: dict = field(default_factory=dict)
    interrupted: bool = False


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
        """Store the values of the recorded signals at time ``t``."""
        self.time[self.rec] = t
        for s in self.signals:
            self.data[s][self.rec] = values[s]
        self.rec += 1

    @staticmethod
    def first_non_finite(values: dict) -> str | None:
        """Name of the first non-finite value, or None."""
        for name, v in values.items():
            if not math.isfinite(v):
                return name
        return None

    # -- checkpoints: the loop's own state (the FMUs' states are saved by the caller) ------------
    def state(self, k: int, values: dict, a_prev: tuple) -> dict:
        """The loop's checkpoint state at step ``k``: last values, lagged inputs (vertical,
        horizontal), and how many samples are recorded (``rec``); the samples themselves travel
        as segments (:meth:`recording`), each written once."""
        return {"k": k, "values": dict(values), "a_prev": a_prev[0], "a_prev_x": a_prev[1], "rec": self.rec}

    def recording(self, start: int, stop: int) -> dict:
        """Recorded samples [start, stop) by name ('time', 'signal/<name>'), copies."""
        arrays = {"time": self.time[start:stop].copy()}
        arrays.update({f"signal/{s}": v[start:stop].copy() for s, v in self.data.items()})
        return arrays

    def restore(self, state: dict) -> None:
        """Continue from a checkpoint's loop state (the FMUs' states are restored by the caller)."""
        n = state["arrays"]["time"].size
        self.time[:n] = state["arrays"]["time"]
        for s in self.signals:
            self.data[s][:n] = state["arrays"][f"signal/{s}"]
        self.rec = n
        self._resume = state

    def run(self, soil_step, soil_get, frames, checkpoint=None) -> tuple[bool, str, bool]:
        """soil_step(t, h) advances the soil, soil_get() -> dict of its signals; ``frames`` is a
        list of (step(t, h, a_base, a_base_x), get() -> dict), all driven by the same base
        signals (vertical, horizontal: 0 where the base moves vertically only).
        ``checkpoint``: (every_steps, save(k, loop_state)) called after every that many steps.
        After :meth:`restore` the loop continues from the checkpoint's step.

        Returns (complete, message, interrupted)."""
        plan, h = self.plan, self.plan.step_s
        self.progress.start()
        t_loop = time.perf_counter()
        bedrock = Bedrock(plan.bedrock) if soil_step is None else None
        bedrock_x = Bedrock(plan.bedrock_x, "bedrock_x") if soil_step is None and plan.horizontal else None
        sway = plan.horizontal
        resume = getattr(self, "_resume", None)
        if resume is None:
            values = {"bedrock_acceleration": 0.0, "bedrock_acceleration_x": 0.0}
            if soil_get:
                values.update(soil_get())
            for _, get in frames:
                values.update(get())
            self.record(self.k0 * h, values)
            a_prev = (values.get("surface_acceleration", 0.0), values.get("surface_acceleration_x", 0.0))
            k0 = self.k0
        else:
            values, k0 = dict(resume["values"]), resume["k"]
            a_prev = (resume["a_prev"], resume.get("a_prev_x", 0.0))
        Interrupt.stepping = True
        k = k0
        try:
            for k in range(k0, self.k0 + self.n):
                if Interrupt.requested:
                    return False, self._stopped(k, Interrupt.why()), True
                t = k * h  # t_k = t0 + k h, t0 = 0
                if soil_step is not None:
                    soil_step(t, h)
                    values.update(soil_get())
                    a_new = (
                        values["surface_acceleration"],
                        values["surface_acceleration_x"] if sway else 0.0,
                    )
                else:
                    a_new = (bedrock.mean_acceleration(t, t + h),
                             bedrock_x.mean_acceleration(t, t + h) if sway else 0.0)  # fmt: skip
                    values["bedrock_acceleration"], values["bedrock_acceleration_x"] = a_new
                a_base = a_new if (plan.order == "gauss-seidel" or soil_step is None) else a_prev
                for step, get in frames:
                    step(t, h, *a_base)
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
            return False, self._stopped(k, f"{Interrupt.why()} inside a step"), True
        finally:
            Interrupt.stepping = False
            self.loop_s = time.perf_counter() - t_loop
        return True, "", False

    def _stopped(self, k: int, why: str) -> str:
        return f"{why} at t = {k * self.plan.step_s:.6g} s of {self.n * self.plan.step_s:.6g} s"

    def result(self, complete=True, message="", interrupted=False, **kw) -> Result:
        """The run's Result with what was recorded so far."""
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
        if is_soil_signal(s) or s in ("bedrock_acceleration", "bedrock_acceleration_x"):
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
    if plan.signals_are_default:  # the sway outputs where the base moves horizontally
        return [(prefix + name, name) for name in outputs if plan.horizontal or not is_sway_output(name)]
    pairs = split_signals(label, plan.signals)
    missing = [v for _, v in pairs if v not in outputs]
    if missing:
        raise ConfigError(
            f"outputs.signals asks for {missing[0]!r}, which the frame FMU does not have; "
            f"its outputs: {', '.join(outputs)}"
        )
    return pairs
