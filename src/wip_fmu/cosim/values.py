"""FMI's variable types as the master moves them (FMI 2.0 and 3.0): which C array and which
fmiXSet/Get function each uses, how each is recorded, and the one check of a value given for a
variable (a start value, an event, an override)."""

from __future__ import annotations

import ctypes
import math
import numbers
from dataclasses import dataclass
from typing import Any, TypeGuard

from ..errors import InputError

#: fmi2Integer is a C int (FMI 2.0, section 2.1.2)
INT_MIN, INT_MAX = -(2**31), 2**31 - 1

Value = float | int | bool | str


@dataclass(frozen=True)
class Kind:
    """One family of fmiXSet/Get calls: FMI 2.0's Real, Integer (with Enumeration), Boolean or
    String, or one of FMI 3.0's types (an Enumeration with Int64)."""

    name: str
    ctype: Any  # the ctypes type: c_double, c_int, c_bool, c_char_p, ...
    setter: str  # fmi2SetReal, fmi3SetFloat64, ...
    getter: str
    column: bool  # recorded as a results.csv column (a String is not: summary.json)


KINDS = {
    # fmi2TypesPlatform.h's fmi2Real, fmi2Integer, fmi2Boolean (an int), fmi2String; not taken from
    # fmpy.fmi2, so that reading a scenario file needs no fmpy (the command line starts faster)
    "Real": Kind("Real", ctypes.c_double, "fmi2SetReal", "fmi2GetReal", True),
    "Integer": Kind("Integer", ctypes.c_int, "fmi2SetInteger", "fmi2GetInteger", True),
    "Boolean": Kind("Boolean", ctypes.c_int, "fmi2SetBoolean", "fmi2GetBoolean", True),
    "String": Kind("String", ctypes.c_char_p, "fmi2SetString", "fmi2GetString", False),
}
#: FMI 3.0's types of values (section 2.4.7.1); Binary and Clock are not moved by this master
_CTYPES3 = {
    "Float64": ctypes.c_double,
    "Float32": ctypes.c_float,
    "Int8": ctypes.c_int8,
    "UInt8": ctypes.c_uint8,
    "Int16": ctypes.c_int16,
    "UInt16": ctypes.c_uint16,
    "Int32": ctypes.c_int32,
    "UInt32": ctypes.c_uint32,
    "Int64": ctypes.c_int64,
    "UInt64": ctypes.c_uint64,
    "Boolean": ctypes.c_bool,
    "String": ctypes.c_char_p,
}
KINDS3 = {
    name: Kind(name, ctype, f"fmi3Set{name}", f"fmi3Get{name}", name != "String") for name, ctype in _CTYPES3.items()
}
#: the whole numbers' ranges: FMI 2.0's Integer and Enumeration, FMI 3.0's integer types
RANGES = {
    "Integer": (INT_MIN, INT_MAX),
    "Enumeration": (INT_MIN, INT_MAX),
    **{f"Int{bits}": (-(2 ** (bits - 1)), 2 ** (bits - 1) - 1) for bits in (8, 16, 32, 64)},
    **{f"UInt{bits}": (0, 2**bits - 1) for bits in (8, 16, 32, 64)},
}
#: FMI 2.0's types by their FMI 3.0 names: a connection between the two versions joins these
SAME = {"Real": "Float64", "Integer": "Int32"}


def kind(type_name: str, fmi: int = 2) -> Kind:
    """The call family of a type: an Enumeration moves through fmi2Set/GetInteger (FMI 2.0,
    section 2.2.3) or fmi3Set/GetInt64 (FMI 3.0, section 2.4.7.1). KeyError: no such family."""
    if fmi == 3:
        return KINDS3["Int64" if type_name == "Enumeration" else type_name]
    return KINDS["Integer" if type_name == "Enumeration" else type_name]


def movable(type_name: str, fmi: int = 2) -> bool:
    """Whether this master sets and gets variables of the type (FMI 3.0's Binary and Clock: no)."""
    try:
        kind(type_name, fmi)
    except KeyError:
        return False
    return True


def joinable(source: str, target: str) -> bool:
    """Whether a connection may join an output of type ``source`` to an input of type ``target``:
    one type, an FMI 2.0 type and its FMI 3.0 equal counted as one."""
    return SAME.get(source, source) == SAME.get(target, target)


def named(type_name: str) -> str:
    """The type with its article: "a Real", "an Integer"."""
    return f"{'an' if type_name[0] in 'AEIOU' else 'a'} {type_name}"


def numeric(value: object) -> TypeGuard[float]:
    """A real number, numpy's included, but not a bool (which Python counts as an int): the one
    test of a number given in a TOML file or a sweep."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def convert(type_name: str, value: object, items: dict[str, int] | None = None) -> Value:
    """``value`` as a value of an FMI variable of type ``type_name`` (an Enumeration's
    ``items``: name -> value), or ValueError with the reason. A Real takes a number; an Integer a
    whole number in a C int's range (3.0 is 3: sweeps make floats); an Enumeration one of its
    items' values or names; a Boolean true or false; a String a string."""
    if type_name in ("Real", "Float64", "Float32"):
        if not numeric(value):
            raise InputError(f"is {named(type_name)}, got {value!r}")
        return float(value)
    if type_name in RANGES:
        if type_name == "Enumeration" and isinstance(value, str) and items is not None:
            if value not in items:
                raise InputError(f"is an Enumeration of {_listed(items)}, got {value!r}")
            return items[value]
        if not (numeric(value) and math.isfinite(value) and value == int(value)):
            raise InputError(f"is {named(type_name)}, got {value!r}")
        number, (low, high) = int(value), RANGES[type_name]
        if not low <= number <= high:
            note = " (a C int)" if type_name in ("Integer", "Enumeration") else ""
            raise InputError(f"is {named(type_name)}{note}, got {number}, outside [{low}, {high}]")
        if type_name == "Enumeration" and items is not None and number not in items.values():
            raise InputError(f"is an Enumeration of {_listed(items)}, got {number}")
        return number
    if type_name == "Boolean":
        if not isinstance(value, bool):
            raise InputError(f"is a Boolean, got {value!r} (write true or false)")
        return value
    if type_name == "String":
        if not isinstance(value, str):
            raise InputError(f"is a String, got {value!r}")
        if "\0" in value:
            raise InputError("is a String: a C string cannot hold a NUL character")
        return value
    raise InputError(f"has type {type_name}, which this master does not set")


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
    if type_name in RANGES:
        return int(text)
    return float(text)
