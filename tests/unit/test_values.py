"""The one check of a value for an FMI 2.0 variable's type (wip_fmu.cosim.values), against the
standard's rules: fmi2Integer is a C int, a Boolean is fmi2True/fmi2False, an Enumeration takes
its items' values (FMI 2.0, sections 2.1.2 and 2.2.3)."""

import ctypes

import numpy as np
import pytest

from wip_fmu.cosim import values

ITEMS = {"idle": 1, "run": 2, "stop": 3}


@pytest.mark.parametrize(
    ("type_name", "given", "expected"),
    [
        ("Real", 2, 2.0),
        ("Real", np.float32(0.5), 0.5),
        ("Integer", 3.0, 3),
        ("Integer", np.int64(-7), -7),
        ("Integer", 2**31 - 1, 2**31 - 1),
        ("Integer", -(2**31), -(2**31)),
        ("Enumeration", "stop", 3),
        ("Enumeration", 2.0, 2),
        ("Boolean", False, False),
        ("String", "héllo", "héllo"),
    ],
)
def test_a_value_of_the_right_type_is_converted(type_name, given, expected):
    converted = values.convert(type_name, given, ITEMS)
    assert converted == expected and type(converted) is type(expected)


@pytest.mark.parametrize(
    ("type_name", "given", "reason"),
    [
        ("Real", True, "is a Real, got True"),
        ("Real", "1", "is a Real, got '1'"),
        ("Integer", 2.5, "is an Integer, got 2.5"),
        ("Integer", float("inf"), "is an Integer, got inf"),
        ("Integer", 2**31, "outside [-2147483648, 2147483647]"),
        ("Integer", True, "is an Integer, got True"),
        ("Enumeration", "fast", "is an Enumeration of idle = 1, run = 2, stop = 3, got 'fast'"),
        ("Enumeration", 0, "got 0"),
        ("Boolean", 1, "is a Boolean, got 1 (write true or false)"),
        ("String", 3, "is a String, got 3"),
        ("String", "a\0b", "cannot hold a NUL character"),
        ("Binary", b"", "has type Binary"),
    ],
)
def test_a_value_of_the_wrong_type_is_refused_with_the_reason(type_name, given, reason):
    with pytest.raises(ValueError) as error:
        values.convert(type_name, given, ITEMS)
    assert reason in str(error.value)


def test_each_type_goes_through_its_own_c_array_and_back():
    for type_name, value in (("Real", 0.25), ("Integer", -5), ("Boolean", True), ("String", "ünï")):
        kind = values.kind(type_name)
        array = (kind.ctype * 1)()
        array[0] = values.c_value(value)
        back = values.from_c(array[0])
        assert (bool(back) if type_name == "Boolean" else back) == value
    assert values.kind("Enumeration") is values.KINDS["Integer"]  # fmi2Set/GetInteger (section 2.2.3)
    assert values.KINDS["Boolean"].ctype is ctypes.c_int  # fmi2Boolean is an int in FMI 2.0
    assert values.from_c(None) == ""  # a NULL string


def test_start_values_are_read_as_the_model_description_writes_them():
    assert values.start_value("Boolean", "true") is True and values.start_value("Boolean", "0") is False
    assert values.start_value("Integer", "-3") == -3 and values.start_value("Enumeration", "2") == 2
    assert values.start_value("Real", "1e-3") == 1e-3 and values.start_value("String", "a b") == "a b"
    assert values.start_value("Real", None) is None
    assert [values.named(t) for t in ("Real", "Integer", "Enumeration")] == ["a Real", "an Integer", "an Enumeration"]
