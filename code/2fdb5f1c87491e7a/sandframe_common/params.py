"""Parameter tables: one declaration per parameter (name, type, default, description with
its unit) from which the FMU adapters register their variables, the scene checks keys and
types, and the cores' ``from_parameters`` read their values. Ranges are not here: each is
checked once, by the config dataclass that owns the field.
"""

import difflib
import inspect
from dataclasses import dataclass

from .errors import ConfigError

# reals: a list, or numbers in text separated by blanks (commas and semicolons are read too, but
# not written: a CSV writer such as ecos' does not quote them, and a comma shifts every column).
KINDS = ("real", "integer", "boolean", "string", "reals")
INT32 = (-(2**31), 2**31 - 1)


@dataclass(frozen=True)
class Param:
    """One FMU parameter: name, kind (real, integer, boolean, string, reals), default, description."""

    name: str
    kind: str
    default: object
    description: str

    @property
    def fmi_type(self) -> str:
        """The FMI variable type of the parameter (a list of reals travels as a String)."""
        return {"real": "Real", "integer": "Integer", "boolean": "Boolean"}.get(self.kind, "String")

    @property
    def fmi_default(self):
        """The default as the FMU variable holds it (a list as blank-separated text)."""
        if self.kind == "reals":
            return format_reals(self.default)
        return self.default


def default_of(owner, name: str):
    """The default of a config dataclass's field (or of a function's keyword): each default is
    declared once, where the core uses it, and the parameter tables read it from there."""
    fields = getattr(owner, "__dataclass_fields__", None)
    if fields is not None:
        return fields[name].default
    return inspect.signature(owner).parameters[name].default


def format_reals(values) -> str:
    """Numbers as the FMU's String variable holds them: blank-separated (no commas, see KINDS)."""
    if isinstance(values, str):
        values = _split_reals(values)
    return " ".join(repr(float(v)) for v in values)


def _split_reals(text: str) -> tuple[float, ...]:
    return tuple(float(x) for x in text.replace(";", " ").replace(",", " ").split())


def _type_error(path: str, value, what: str) -> ConfigError:
    return ConfigError(f"{path} = {value!r} is not allowed: expected {what}")


def coerce(param: Param, value, path: str | None = None):
    """``value`` as the parameter's Python type, or a ConfigError naming ``path``."""
    path = path or param.name
    kind = param.kind
    if kind == "real":
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise _type_error(path, value, "a number")
        return float(value)
    if kind == "integer":
        if isinstance(value, bool) or not isinstance(value, int):
            if not (isinstance(value, float) and value.is_integer() and abs(value) < 2**53):
                raise _type_error(path, value, "an integer")
        value = int(value)
        if not INT32[0] <= value <= INT32[1]:  # what the FMU's Integer variable can hold
            raise _type_error(
                path, value, f"an integer in {INT32[0]} .. {INT32[1]} (an FMI Integer is 32-bit)"
            )
        return value
    if kind == "boolean":
        if not isinstance(value, bool | int) or value not in (0, 1, True, False):
            raise _type_error(path, value, "true or false")
        return bool(value)
    if kind == "string":
        if not isinstance(value, str):
            raise _type_error(path, value, "a string")
        return value
    if isinstance(value, str):
        try:
            return _split_reals(value)
        except ValueError:
            raise _type_error(path, value, "numbers separated by blanks") from None
    items = value if isinstance(value, list | tuple) else [value]
    out = []
    for k, x in enumerate(items):
        if isinstance(x, bool) or not isinstance(x, int | float):
            raise _type_error(f"{path}[{k}]", x, "a number")
        out.append(float(x))
    return tuple(out)


def did_you_mean(given, names, form: str = "'{}'") -> str:
    """' (did you mean 'x'?)' for the closest of ``names`` to ``given``, or '' when none is
    close; ``form`` shapes the suggestion (e.g. "'[{}]'" for a section, "'soil.{}'")."""
    near = difflib.get_close_matches(str(given), [str(n) for n in names], n=1)
    return f" (did you mean {form.format(near[0])}?)" if near else ""


def unknown_key(path: str, key: str, names) -> ConfigError:
    """The error for a key that is not in a parameter table, with the nearest name."""
    return ConfigError(
        f"{path}{key} is not a known key{did_you_mean(key, names)}; allowed: {', '.join(names)}"
    )


def parse(table: tuple[Param, ...], mapping: dict, prefix: str = "") -> dict:
    """Defaults filled in, unknown names refused, types checked. ``prefix`` (e.g. 'soil.')
    goes before each name in the messages."""
    by_name = {p.name: p for p in table}
    out = {p.name: coerce(p, p.default) if p.kind == "reals" else p.default for p in table}
    for key, value in mapping.items():
        if key not in by_name:
            raise unknown_key(prefix, key, by_name)
        out[key] = coerce(by_name[key], value, prefix + key)
    return out
