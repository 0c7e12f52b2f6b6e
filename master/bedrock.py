"""Bedrock motion for scenes without soil: the mean acceleration over each step.

The same closed forms as the soil FMU's base (a displacement A sin 2 pi f t, a velocity
A sin, an acceleration A sin, or a piecewise-linear record), so a structure driven
directly sees the bedrock exactly as the soil's base moves.
"""

import math

import numpy as np


def _velocity(kind: str, amp: float, w: float, t: float) -> float:
    if kind == "displacement":
        return amp * w * math.cos(w * t)
    if kind == "velocity":
        return amp * math.sin(w * t)
    return amp * (1.0 - math.cos(w * t)) / w  # acceleration A sin


class Bedrock:
    def __init__(self, spec: dict):
        self.kind = spec.get("kind", "displacement")
        self.amp = float(spec.get("amplitude", 4e-4))
        self.w = 2.0 * math.pi * float(spec.get("frequency_hz", 20.0))
        if self.kind == "record":
            data = np.genfromtxt(
                spec["record_file"],
                delimiter="," if spec["record_file"].endswith(".csv") else None,
                comments="#",
            )
            data = data[~np.isnan(data[:, 0])]  # a header line reads as NaN
            bad = np.flatnonzero(~np.isfinite(data[:, 1]))
            if bad.size:
                raise ValueError(
                    f"bedrock.record_file sample {bad[0]} (t = {data[bad[0], 0]!r} s) is not "
                    "allowed: expected a finite acceleration"
                )
            self.t_rec, self.a_rec = data[:, 0], data[:, 1]

    def mean_acceleration(self, t0: float, t1: float) -> float:
        if self.kind == "record":
            ts = np.concatenate([[t0], self.t_rec[(self.t_rec > t0) & (self.t_rec < t1)], [t1]])
            a = np.interp(ts, self.t_rec, self.a_rec, left=0.0, right=0.0)
            return float(np.sum(0.5 * (a[1:] + a[:-1]) * np.diff(ts)) / (t1 - t0))
        return (_velocity(self.kind, self.amp, self.w, t1) - _velocity(self.kind, self.amp, self.w, t0)) / (
            t1 - t0
        )
