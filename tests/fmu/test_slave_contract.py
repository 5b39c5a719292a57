"""The C-to-Python contract (``wip_fmu/native/slave_contract.py``) against both of its sides: the
names the runtimes' C sources use are the contract's, all of them; and the slaves of both FMI
versions, as the build makes them, have what their runtime reads and calls."""

from __future__ import annotations

import re

import pytest

from wip_fmu.native import HERE, RUNTIMES, SHARED, slave_contract
from wip_fmu.registry import FMUS

#: the sources that talk to the slave object: all the runtimes' but the interpreter's loading and start
SOURCES = [
    *(p for units in RUNTIMES.values() for p in units),
    *(p for p in SHARED if p.name not in ("python_loader.c", "carried_python.c")),
    HERE / "fmi3_runtime.h",  # its table of value types
]
#: identifier-like literals of those sources that are not the slave's: resources/runtime.txt's
#: keys and values, a log's words, an argument's name in a refusal, fopen's mode, the calls'
#: prefixes, a type's name attribute, and the pieces "set_"/"get_" that fmi3_runtime.h's
#: VALUE_TYPES table joins to each type
NOT_THE_SLAVES = {
    "guid", "class", "module", "path", "state", "serialize", "interface",
    "exception", "unknown", "default", "nominals", "rb", "fmi2", "fmi3", "__name__", "set_", "get_",
}  # fmt: skip
LITERAL = re.compile(r'"([A-Za-z_][A-Za-z0-9_]*)"')
#: snake_case, or one of the camelCase fields of a Python result
SLAVE_LIKE = re.compile(r"_?[a-z][a-z0-9_]*")


def used_names() -> set[str]:
    """Every name the C sources give the slave: the snake_case literals (comments left out) and the
    update result's fields, and FMI 3.0's value methods expanded from its VALUE_TYPES table."""
    found = set()
    for source in SOURCES:
        text = re.sub(r"/\*.*?\*/", "", source.read_text(), flags=re.S)
        for literal in LITERAL.findall(text):
            if SLAVE_LIKE.fullmatch(literal) or literal in slave_contract.UPDATE_RESULT:
                found.add(literal)
        if source.name == "fmi3_runtime.h":
            table = re.search(r"#define VALUE_TYPES\(X\)(.*?)\n\S", text, re.S)
            assert table, "fmi3_runtime.h: VALUE_TYPES not found"
            types = re.findall(r"X\(\w+, (\w+)\)", table.group(1))
            assert tuple(types) == slave_contract.FMI3_TYPES
            found |= set(slave_contract.fmi3_values(tuple(types)))
    return found - NOT_THE_SLAVES


def test_the_c_sources_use_the_contracts_names_and_no_other():
    used, contract = used_names(), slave_contract.names()
    assert used - contract == set(), "names the C sources use that slave_contract.py lacks"
    assert contract - used == set(), "names of slave_contract.py no C source uses"


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("entry", FMUS, ids=[e.name for e in FMUS])
def test_every_slave_has_what_its_runtime_needs(entry, fmi, tmp_path):
    """The slave class as the build's script makes it (the model first, then the wrapper of its
    FMI version), constructed with the contract's keywords: its methods and attributes."""
    if fmi == 2:
        from wip_fmu.fmi.fmi2 import WipSlave as Wrapper
    else:
        from wip_fmu.fmi.fmi3 import WipSlave3 as Wrapper
    bases = (entry.model_class(), Wrapper)
    if fmi == 3:
        from pythonfmu3 import Fmi3Slave

        bases += (Fmi3Slave,)
    slave_class = type(entry.name, bases, {})
    slave = slave_class(**dict(zip(slave_contract.CONSTRUCTOR, ("contract", str(tmp_path), False))))
    missing = [m for m in slave_contract.required(fmi) if not callable(getattr(slave, m, None))]
    assert missing == []
    assert all(hasattr(slave, a) for a in slave_contract.ATTRIBUTES)
    assert all(callable(getattr(slave, m, None)) for m in slave_contract.EXCHANGE)
