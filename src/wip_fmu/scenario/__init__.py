"""Scenario files: TOML in, a validated frozen :class:`Scenario` out, then bound to FMUs as a :class:`Setup`.

Every mistake is a :class:`ScenarioError` of one line, ``FILE: key: reason``. Loading
(``loading``) checks the file alone (keys, types, ranges, the CSV tables); binding (``binding``)
checks it against the FMUs: their model descriptions (components, variables, causality,
variability) and the FMUs themselves, which are given every value the run will set and refuse
what their own rules refuse. Nothing runs before both pass. The keys are documented in
``scenarios/README.md``.
"""

from .binding import Setup, bind
from .loading import from_document, load
from .reader import ScenarioError, TomlTable, read_description, read_toml
from .specs import DisturbanceSpec, EventSpec, Expectation, Scenario, StartValue

__all__ = [
    "DisturbanceSpec",
    "EventSpec",
    "Expectation",
    "Scenario",
    "ScenarioError",
    "Setup",
    "StartValue",
    "TomlTable",
    "bind",
    "from_document",
    "load",
    "read_description",
    "read_toml",
]
