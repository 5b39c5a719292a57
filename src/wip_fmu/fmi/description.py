"""The model description that pythonfmu writes, completed: units with their definitions, the true
output dependencies and the InitialUnknowns (pythonfmu 0.7.0 writes none of them; without the
dependencies a host sees feedthrough everywhere, and `fmpy validate` refuses outputs missing from
InitialUnknowns)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING
from xml.etree.ElementTree import Element, SubElement

if TYPE_CHECKING:
    from .base import Var

#: Base-unit exponents (FMI 2.0, section 2.2.2) of every unit the FMUs use.
UNITS: dict[str, dict[str, int]] = {
    "1": {},  # dimensionless
    "s": {"s": 1},
    "1/s": {"s": -1},
    "m": {"m": 1},
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "m/s2": {"m": 1, "s": -2},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "J": {"kg": 1, "m": 2, "s": -2},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "kg2.m4/s2": {"kg": 2, "m": 4, "s": -2},
}


def complete(root: Element, declared: Sequence[Var]) -> Element:
    """``root`` (pythonfmu's ``fmiModelDescription``) with the units, ``UnitDefinitions`` and
    ``ModelStructure`` of the variables ``declared``, in the order they were registered."""
    variables = root.find("ModelVariables")
    index = {var.name: i + 1 for i, var in enumerate(declared)}
    for element, var in zip(variables, declared):
        if var.unit is not None:
            element[0].set("unit", var.unit)
    units = sorted({var.unit for var in declared if var.unit is not None})
    definitions = Element("UnitDefinitions")
    for unit in units:
        SubElement(
            SubElement(definitions, "Unit", name=unit),
            "BaseUnit",
            {key: str(value) for key, value in UNITS[unit].items()},
        )
    position = list(root).index(root.find("CoSimulation")) + 1
    root.insert(position, definitions)

    structure = root.find("ModelStructure")
    for child in list(structure):
        structure.remove(child)
    outputs = [var for var in declared if var.causality == "output"]
    parameters = [var.name for var in declared if var.causality == "parameter"]
    if outputs:
        section = SubElement(structure, "Outputs")
        for var in outputs:
            SubElement(
                section,
                "Unknown",
                index=str(index[var.name]),
                dependencies=" ".join(str(index[name]) for name in var.depends_on),
            )
        section = SubElement(structure, "InitialUnknowns")
        for var in outputs:
            knowns = sorted(
                index[name] for name in (*var.depends_on, *(parameters if var.init_params is None else var.init_params))
            )
            SubElement(section, "Unknown", index=str(index[var.name]), dependencies=" ".join(map(str, knowns)))
    return root
