"""Closed forms of the prescribed bedrock motion: one implementation for the soil's base
(compiled into the DEM kernel) and for a structure driven directly by the bedrock.

Kinds (int codes, so the numba kernel can take them): a harmonic displacement
y = A sin(w t), velocity v = A sin(w t) or acceleration a = A sin(w t), each starting at
rest in the integrated quantities (the displacement form starts with v = A w: the paper's
impulsive start), or, with a ramp of N whole cycles (t_ramp = N / f), with the prescribed
quantity's amplitude rising smoothly from 0: a start at rest in all three.
MOTION_CONSTANT_ACCELERATION: the acceleration is given step by step (a record's step mean,
or an FMU input) and integrated by the caller.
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


def harmonic_motion(kind, amp, omega_f, t, t_ramp):
    """(y [m], v [m/s], a [m/s2]) of the base at ``t`` [s] for a harmonic ``kind`` code.

    ``t_ramp`` > 0: the prescribed quantity's amplitude rises as r(t) = (1 - cos(pi t / t_ramp)) / 2
    up to t_ramp, then stays A; the other two follow by exact differentiation or integration
    (a consistent triple, at rest at t = 0). t_ramp = 0: the paper's impulsive start.
    Plain Python on floats: numba compiles this same function into the DEM kernel."""
    w = omega_f
    if t_ramp <= 0.0:
        s, c = math.sin(w * t), math.cos(w * t)
        if kind == MOTION_HARMONIC_DISPLACEMENT:
            return amp * s, amp * w * c, -amp * w * w * s
        if kind == MOTION_HARMONIC_VELOCITY:
            return amp * (1.0 - c) / w, amp * s, amp * w * c
        return amp * (t - s / w) / w, amp * (1.0 - c) / w, amp * s
    b = math.pi / t_ramp
    tr = min(t, t_ramp)
    s, c = math.sin(w * tr), math.cos(w * tr)
    r = 0.5 * (1.0 - math.cos(b * tr))
    r1 = 0.5 * b * math.sin(b * tr)
    r2 = 0.5 * b * b * math.cos(b * tr)
    if kind == MOTION_HARMONIC_DISPLACEMENT:
        if t >= t_ramp:
            s, c = math.sin(w * t), math.cos(w * t)
            return amp * s, amp * w * c, -amp * w * w * s
        return amp * r * s, amp * (r1 * s + r * w * c), amp * (r2 * s + 2.0 * r1 * w * c - r * w * w * s)
    # I(t) = int_0^t r sin(w u) du and K(t) = int_0^t I, in closed form (w != b: ramps of whole cycles)
    p, m = w + b, w - b
    i_t = 0.5 * (1.0 - c) / w - 0.25 * ((1.0 - math.cos(p * tr)) / p + (1.0 - math.cos(m * tr)) / m)
    k_t = 0.5 * (tr - s / w) / w - 0.25 * ((tr - math.sin(p * tr) / p) / p + (tr - math.sin(m * tr) / m) / m)
    if kind == MOTION_HARMONIC_VELOCITY:
        if t < t_ramp:
            return amp * i_t, amp * r * s, amp * (r1 * s + r * w * c)
        st, ct = math.sin(w * t), math.cos(w * t)
        return amp * (i_t + (c - ct) / w), amp * st, amp * w * ct
    if t < t_ramp:
        return amp * k_t, amp * i_t, amp * r * s
    st, ct = math.sin(w * t), math.cos(w * t)
    dt = t - t_ramp
    return (amp * (k_t + i_t * dt + (dt * c - (st - s) / w) / w), amp * (i_t + (c - ct) / w), amp * st)


def ramp_seconds(kind: str, ramp_cycles: int, frequency_hz: float) -> float:
    """Length of the amplitude ramp [s] of a base motion: ``ramp_cycles`` / f for the harmonic
    kinds, 0 for the paper's impulsive start and for everything else (records, inputs)."""
    harmonic = kind in ("displacement", "velocity", "acceleration")
    return ramp_cycles / frequency_hz if harmonic and ramp_cycles else 0.0


def harmonic_mean_acceleration(
    kind: int, amp: float, omega_f: float, t0: float, t1: float, t_ramp: float = 0.0
) -> float:
    """Mean acceleration over [t0, t1] [m/s2]: the change of the closed-form velocity / (t1 - t0)."""
    v1 = harmonic_motion(kind, amp, omega_f, t1, t_ramp)[1]
    return (v1 - harmonic_motion(kind, amp, omega_f, t0, t_ramp)[1]) / (t1 - t0)


MAX_RAMP_CYCLES = 1000
# The paper's bedrock motion, the default of the soil FMU and of a scene: A sin(2 pi f t) in
# displacement with A = 4e-4 m at f = 20 Hz (peak acceleration 6.3 m/s2).
DEFAULT_AMPLITUDE = 4e-4  # [m]
DEFAULT_FREQUENCY_HZ = 20.0
MAX_BASE_ACCELERATION_M_S2 = 1.0e4  # 1000 g: two orders above any recorded earthquake
MAX_FREQUENCY_HZ = 1.0e5
BASE_KINDS = ("displacement", "velocity", "acceleration", "record", "white_noise", "sweep", "input", "none")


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
