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
    except (TypeError, ValueError):
        return False


def require_positive(name: str, value) -> None:
    require(name, value, "a finite number > 0", finite(value) and float(value) > 0.0)


def require_nonnegative(name: str, value) -> None:
    require(name, value, "a finite number >= 0", finite(value) and float(value) >= 0.0)
