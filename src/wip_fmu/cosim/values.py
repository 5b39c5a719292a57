"""FMI 2.0's variable types as the master moves them: which C array and which fmi2Set/Get
function each uses, how each is recorded, and the one check of a value given for a variable
(a start value, an event, an override)."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from fmpy.fmi2 import fmi2Boolean, fmi2Integer, fmi2Real, fmi2String

#: fmi2Integer is a C int (FMI 2.0, section 2.1.2)
INT_MIN, INT_MAX = -(2**31), 2**31 - 1

Value = float | int | bool | str


@dataclass(frozen=True)
class Kind:
    """One family of fmi2Set/Get calls: Real, Integer (with Enumeration), Boolean or String."""

    name: str
    ctype: type
    setter: str  # fmi2SetReal, ...
    getter: str
    column: bool  # recorded as a results.csv column (a String is not: summary.json)


KINDS = {
    "Real": Kind("Real", fmi2Real, "fmi2SetReal", "fmi2GetReal", True),
    "Integer": Kind("Integer", fmi2Integer, "fmi2SetInteger", "fmi2GetInteger", True),
    "Boolean": Kind("Boolean", fmi2Boolean, "fmi2SetBoolean", "fmi2GetBoolean", True),
    "String": Kind("String", fmi2String, "fmi2SetString", "fmi2GetString", False),
}


def kind(type_name: str) -> Kind:
    """The call family of an FMI 2.0 type: an Enumeration moves through fmi2Set/GetInteger (section 2.2.3)."""
    return KINDS["Integer" if type_name == "Enumeration" else type_name]


def named(type_name: str) -> str:
    """The type with its article: "a Real", "an Integer"."""
    return f"{'an' if type_name[0] in 'AEIOU' else 'a'} {type_name}"


def _number(value: object) -> bool:
    """A real number, numpy's included, but not a bool (which Python counts as an int)."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def convert(type_name: str, value: object, items: dict[str, int] | None = None) -> Value:
    """``value`` as a value of an FMI 2.0 variable of type ``type_name`` (an Enumeration's
    ``items``: name -> value), or ValueError with the reason. A Real takes a number; an Integer a
    whole number in a C int's range (3.0 is 3: sweeps make floats); an Enumeration one of its
    items' values or names; a Boolean true or false; a String a string."""
    if type_name == "Real":
        if not _number(value):
            raise ValueError(f"is a Real, got {value!r}")
        return float(value)
    if type_name in ("Integer", "Enumeration"):
        if type_name == "Enumeration" and isinstance(value, str) and items is not None:
            if value not in items:
                raise ValueError(f"is an Enumeration of {_listed(items)}, got {value!r}")
            return items[value]
        if not (_number(value) and math.isfinite(value) and value == int(value)):
            raise ValueError(f"is an {type_name}, got {value!r}")
        number = int(value)
        if not INT_MIN <= number <= INT_MAX:
            raise ValueError(f"is an {type_name} (a C int), got {number}, outside [{INT_MIN}, {INT_MAX}]")
        if type_name == "Enumeration" and items is not None and number not in items.values():
            raise ValueError(f"is an Enumeration of {_listed(items)}, got {number}")
        return number
    if type_name == "Boolean":
        if not isinstance(value, bool):
            raise ValueError(f"is a Boolean, got {value!r} (write true or false)")
        return value
    if type_name == "String":
        if not isinstance(value, str):
            raise ValueError(f"is a String, got {value!r}")
        if "\0" in value:
            raise ValueError("is a String: a C string cannot hold a NUL character")
        return value
    raise ValueError(f"has type {type_name}, which an FMI 2.0 master cannot set")


def _listed(items: dict[str, int]) -> str:
    return ", ".join(f"{name} = {value}" for name, value in items.items())


def c_value(value: Value) -> float | int | bytes:
    """What goes into a C array of the value's kind: a Boolean as 1 or 0, a String as UTF-8 bytes."""
    if isinstance(value, str):
        return value.encode("utf-8")
    if isinstance(value, bool):
        return int(value)
    return value


def from_c(value: float | int | bytes | None) -> float | int | str:
    """A value read from a C array: a String decoded (NULL: empty), the others as they are."""
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    return "" if value is None else value


def start_value(type_name: str, text: str | None, items: dict[str, int] | None = None) -> Value | None:
    """A start value as the model description writes it (``true``/``1`` for a Boolean)."""
    if text is None:
        return None
    if type_name == "Boolean":
        return text in ("true", "1")
    if type_name == "String":
        return text
    if type_name in ("Integer", "Enumeration"):
        return int(text)
    return float(text)
