"""The model description that pythonfmu writes, completed: units with their definitions, the true
output dependencies and the InitialUnknowns (pythonfmu 0.7.0 writes none of them; without the
dependencies a host sees feedthrough everywhere, and `fmpy validate` refuses outputs missing from
InitialUnknowns)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING
from xml.etree.ElementTree import Element, SubElement

if TYPE_CHECKING:
    from .variables import Var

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
    "N.m/(rad.s)": {"kg": 1, "m": 2, "s": -3, "rad": -1},
    "kg2.m4/s2": {"kg": 2, "m": 4, "s": -2},
}


def unit_definitions(declared: Sequence[Var]) -> Element:
    """``UnitDefinitions`` of the units of ``declared`` (the same element in FMI 2.0 and 3.0)."""
    definitions = Element("UnitDefinitions")
    for unit in sorted({var.unit for var in declared if var.unit is not None}):
        SubElement(
            SubElement(definitions, "Unit", name=unit),
            "BaseUnit",
            {key: str(value) for key, value in UNITS[unit].items()},
        )
    return definitions


def initial_knowns(var: Var, declared: Sequence[Var]) -> list[str]:
    """The names an output's initial value depends on: its feedthrough inputs and its parameters."""
    parameters = [v.name for v in declared if v.causality == "parameter"]
    return [*var.depends_on, *(parameters if var.init_params is None else var.init_params)]


def required(root: Element, tag: str) -> Element:
    """The element ``tag`` of pythonfmu(3)'s model description (its writer always has it)."""
    found = root.find(tag)
    if found is None:
        raise ValueError(f"the model description has no {tag}")
    return found


def complete(root: Element, declared: Sequence[Var]) -> Element:
    """``root`` (pythonfmu's FMI 2.0 ``fmiModelDescription``) with the units, ``UnitDefinitions``
    and ``ModelStructure`` of the variables ``declared``, in the order they were registered."""
    variables = required(root, "ModelVariables")
    index = {var.name: i + 1 for i, var in enumerate(declared)}
    for element, var in zip(variables, declared):
        if var.unit is not None:
            element[0].set("unit", var.unit)
    position = list(root).index(required(root, "CoSimulation")) + 1
    root.insert(position, unit_definitions(declared))

    structure = required(root, "ModelStructure")
    for child in list(structure):
        structure.remove(child)
    outputs = [var for var in declared if var.causality == "output"]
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
            knowns = sorted(index[name] for name in initial_knowns(var, declared))
            SubElement(section, "Unknown", index=str(index[var.name]), dependencies=" ".join(map(str, knowns)))
    return root


def complete3(
    root: Element, declared: Sequence[Var], references: dict[str, int], options: dict[str, dict[str, str]]
) -> Element:
    """``root`` (pythonfmu3's FMI 3.0 ``fmiModelDescription``) with ``UnitDefinitions``, the
    capabilities ``options`` (interface element -> attribute -> value) set on its ``CoSimulation``
    and ``ModelExchange`` (pythonfmu3 0.3.4 writes one value for all of them), and
    ``ModelStructure`` by value reference (``references``: name -> vr): each output's dependencies,
    the continuous states' derivatives and the event indicators as pythonfmu3 wrote them, and the
    InitialUnknowns."""
    interfaces = [element for element in root if element.tag in options]
    for element in interfaces:
        for name, value in options[element.tag].items():
            element.set(name, value)
    if root.find("UnitDefinitions") is None:
        root.insert(list(root).index(interfaces[-1]) + 1, unit_definitions(declared))
    structure = required(root, "ModelStructure")
    derivatives = [element for element in structure if element.tag == "ContinuousStateDerivative"]
    indicators = [element for element in structure if element.tag == "EventIndicator"]
    for child in list(structure):
        structure.remove(child)
    outputs = [var for var in declared if var.causality == "output"]
    for var in outputs:
        dependencies = " ".join(str(references[name]) for name in var.depends_on)
        SubElement(structure, "Output", valueReference=str(references[var.name]), dependencies=dependencies)
    structure.extend(derivatives)  # Output, ContinuousStateDerivative, InitialUnknown, EventIndicator
    for var in outputs:
        knowns = " ".join(map(str, sorted(references[name] for name in initial_knowns(var, declared))))
        SubElement(structure, "InitialUnknown", valueReference=str(references[var.name]), dependencies=knowns)
    structure.extend(indicators)  # last, by FMI 3.0's order
    return root
