"""Input errors that name the parameter, its value and what is allowed."""

import math


class ConfigError(ValueError):
    """A parameter is outside its allowed range.

    The message always names the parameter, the value given and the range.
    """


def require(name: str, value, allowed: str, ok: bool) -> None:
    """Raise :class:`ConfigError` unless ``ok``; ``allowed`` describes the valid range."""
    if not ok:
        raise ConfigError(f"{name} = {value!r} is not allowed: expected {allowed}")


def finite(value) -> bool:
    try:
        return math.isfinite(float(value))
    except (TypeError, ValueError, OverflowError):
        return False


def require_positive(name: str, value) -> None:
    require(name, value, "a finite number > 0", finite(value) and float(value) > 0.0)


def require_nonnegative(name: str, value) -> None:
    require(name, value, "a finite number >= 0", finite(value) and float(value) >= 0.0)


def require_range(
    name: str, value, lo: float, hi: float, unit: str = "", lo_open=False, hi_open=False
) -> None:
    """``value`` finite and within [lo, hi] (open ends as asked); the message gives the interval."""
    left, right = ("(" if lo_open else "["), (")" if hi_open else "]")
    ok = finite(value) and (lo < float(value) if lo_open else lo <= float(value))
    ok = ok and (float(value) < hi if hi_open else float(value) <= hi)
    require(name, value, f"a finite number in {left}{lo:g}, {hi:g}{right}{' ' + unit if unit else ''}", ok)


def require_int_range(name: str, value, lo: int, hi: int) -> None:
    ok = isinstance(value, int) and not isinstance(value, bool) and lo <= value <= hi
    require(name, value, f"an integer in [{lo}, {hi}]", ok)
