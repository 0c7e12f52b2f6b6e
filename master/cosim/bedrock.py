"""Bedrock motion for scenes without soil: the mean acceleration over each step.

The closed forms and the record reader are the soil base's own (sandframe_common), so a
structure driven directly sees the bedrock exactly as the soil's base moves.
"""

import math

from sandframe_common.broadband import BROADBAND_KINDS, RECORD_KINDS, broadband_record, check_broadband
from sandframe_common.motion import (
    HARMONIC_KINDS,
    check_base_motion,
    harmonic_mean_acceleration,
    ramp_seconds,
)
from sandframe_common.records import check_coverage, read_record, record_mean_acceleration


class Bedrock:
    """The base motion of a plan's [bedrock] (a plan fills in kind, amplitude and frequency)."""

    def __init__(self, spec: dict, name: str = "bedrock"):
        self.kind = spec["kind"]
        if self.kind == "none":  # a still base along this axis
            self.t_rec, self.pad = (), False
            return
        self.amp = float(spec["amplitude"])
        freq = float(spec["frequency_hz"])
        self.w = 2.0 * math.pi * freq
        self.t_ramp = ramp_seconds(self.kind, int(spec.get("ramp_cycles", 0)), freq)
        rec_a = ()
        if self.kind in BROADBAND_KINDS:  # generated exactly as the soil FMU generates it
            band = (float(spec["band_low_hz"]), float(spec["band_high_hz"]), float(spec["signal_duration_s"]))
            check_broadband(self.kind, self.amp, *band, prefix=f"{name}.")
            self.t_rec, self.a_rec = broadband_record(
                self.kind, self.amp, *band, int(spec.get("noise_seed", 1))
            )
            rec_a = self.a_rec
        elif self.kind == "record":
            self.t_rec, self.a_rec = read_record(
                spec.get("record_file", ""),
                f"{name}.record_file",
                scale=float(spec.get("record_scale", 1.0)),
                start_s=float(spec.get("record_start_s", 0.0)),
                end_s=float(spec.get("record_end_s", 0.0)),
                taper_s=float(spec.get("record_taper_s", 0.0)),
                baseline=bool(spec.get("record_baseline", False)),
            )
            rec_a = self.a_rec
        self.pad = bool(spec.get("record_pad", False)) or self.kind in BROADBAND_KINDS
        check_base_motion(self.kind, self.amp, freq, rec_a, prefix=f"{name}.")
        self.name = name

    def mean_acceleration(self, t0: float, t1: float) -> float:
        """Mean acceleration of the base over [t0, t1] [m/s2]: what the soil base integrates."""
        if self.kind == "none":
            return 0.0
        if self.kind in RECORD_KINDS:
            check_coverage(self.t_rec, t1, f"{self.name}.record_file", self.pad, start_s=t0)
            return record_mean_acceleration(self.t_rec, self.a_rec, t0, t1)
        return harmonic_mean_acceleration(HARMONIC_KINDS[self.kind], self.amp, self.w, t0, t1, self.t_ramp)
