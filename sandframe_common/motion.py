"""Closed forms of the prescribed bedrock motion: one implementation for the soil's base
(compiled into the DEM kernel) and for a structure driven directly by the bedrock.

Kinds (int codes, so the numba kernel can take them): a harmonic displacement
y = A sin(w t), velocity v = A sin(w t) or acceleration a = A sin(w t), each starting at
rest in the integrated quantities (the displacement form starts with v = A w: the paper's
impulsive start). MOTION_CONSTANT_ACCELERATION: the acceleration is given step by step
(a record's step mean, or an FMU input) and integrated by the caller.
"""

import math

MOTION_HARMONIC_DISPLACEMENT = 0
MOTION_HARMONIC_VELOCITY = 1
MOTION_HARMONIC_ACCELERATION = 2
MOTION_CONSTANT_ACCELERATION = 3

HARMONIC_KINDS = {
    "displacement": MOTION_HARMONIC_DISPLACEMENT,
    "velocity": MOTION_HARMONIC_VELOCITY,
    "acceleration": MOTION_HARMONIC_ACCELERATION,
}


def harmonic_motion(kind, amp, omega_f, t):
    """(y [m], v [m/s], a [m/s2]) of the base at ``t`` [s] for a harmonic ``kind`` code.

    Plain Python on floats: numba compiles this same function into the DEM kernel."""
    s, c = math.sin(omega_f * t), math.cos(omega_f * t)
    if kind == MOTION_HARMONIC_DISPLACEMENT:
        return amp * s, amp * omega_f * c, -amp * omega_f * omega_f * s
    if kind == MOTION_HARMONIC_VELOCITY:
        return amp * (1.0 - c) / omega_f, amp * s, amp * omega_f * c
    return amp * (t - s / omega_f) / omega_f, amp * (1.0 - c) / omega_f, amp * s


def harmonic_mean_acceleration(kind: int, amp: float, omega_f: float, t0: float, t1: float) -> float:
    """Mean acceleration over [t0, t1] [m/s2]: the change of the closed-form velocity / (t1 - t0)."""
    return (harmonic_motion(kind, amp, omega_f, t1)[1] - harmonic_motion(kind, amp, omega_f, t0)[1]) / (
        t1 - t0
    )


MAX_BASE_ACCELERATION_M_S2 = 1.0e4  # 1000 g: two orders above any recorded earthquake
MAX_FREQUENCY_HZ = 1.0e5
BASE_KINDS = ("displacement", "velocity", "acceleration", "record", "input", "none")


def peak_acceleration(kind: str, amp: float, frequency_hz: float) -> float:
    """Peak |a| [m/s2] of a harmonic kind (0 for the others)."""
    w = 2.0 * math.pi * frequency_hz
    return abs(amp) * {"displacement": w * w, "velocity": w, "acceleration": 1.0}.get(kind, 0.0)


def check_base_motion(
    kind: str, amplitude: float, frequency_hz: float, record_a=(), prefix: str = ""
) -> None:
    """The checks every base motion passes: known kind, finite numbers, peak acceleration
    within ``MAX_BASE_ACCELERATION_M_S2``. Raises ConfigError naming ``prefix + field``."""
    from .errors import ConfigError, finite, require, require_range

    require(
        prefix + "kind" if prefix else "excitation_kind", kind, " | ".join(BASE_KINDS), kind in BASE_KINDS
    )
    require(prefix + "amplitude", amplitude, "a finite number", finite(amplitude))
    require_range(prefix + "frequency_hz", frequency_hz, 0.0, MAX_FREQUENCY_HZ, "Hz", lo_open=True)
    peak = peak_acceleration(kind, amplitude, frequency_hz)
    if peak > MAX_BASE_ACCELERATION_M_S2:
        raise ConfigError(
            f"{prefix}amplitude = {amplitude!r} is not allowed: with kind = {kind!r} at {frequency_hz:g} Hz "
            f"its peak acceleration is {peak:.3g} m/s2; expected at most {MAX_BASE_ACCELERATION_M_S2:g} m/s2"
        )
    for k, a in enumerate(record_a):
        if not (math.isfinite(float(a)) and abs(float(a)) <= MAX_BASE_ACCELERATION_M_S2):
            raise ConfigError(
                f"{prefix}record sample {k} = {float(a)!r} m/s2 is not allowed: expected a finite "
                f"acceleration with |a| <= {MAX_BASE_ACCELERATION_M_S2:g} m/s2"
            )


def check_input_acceleration(name: str, value: float, t: float) -> None:
    """An acceleration given step by step (an FMU input): finite and bounded."""
    from .errors import ConfigError

    if not (math.isfinite(value) and abs(value) <= MAX_BASE_ACCELERATION_M_S2):
        raise ConfigError(
            f"{name} = {value!r} at t = {t:.6g} s is not allowed: expected a finite number with "
            f"|a| <= {MAX_BASE_ACCELERATION_M_S2:g} m/s2"
        )
