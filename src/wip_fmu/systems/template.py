"""System templates: the closed loops a scenario can run on, each a set of components (the FMUs of
the build), their connections, and which scenario keys go to which FMU. A scenario names its
template with ``[system] controller``; the scenario code is generic over them, so that a new
controller FMU is a new template (and its wrapper), registered with :func:`register`."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..cosim.system import Component, Connection, System
from ..cosim.values import Value
from ..errors import InputError

if TYPE_CHECKING:
    from ..cosim.result import Result
    from ..cosim.row_store import Table
    from ..scenario.binding import Setup
    from ..scenario.reader import TomlTable
    from ..scenario.specs import Scenario, StartValue


def _no_check(_key: str, _value: float) -> str | None:
    return None


@dataclass(frozen=True)
class KeyTable:
    """A scenario table whose keys set a parameter of some components under another name: e.g.
    ``[initial] theta_b`` is the plant's ``theta_b_0``. ``check(key, value)``: the reason a value is
    refused, or None (the FMUs judge the rest at binding)."""

    name: str
    components: tuple[str, ...]
    parameters: Mapping[str, str]  # key -> variable
    check: Callable[[str, float], str | None] = _no_check


@dataclass(frozen=True)
class Design:
    """A scenario table that a template designs start values from: ``read`` checks the table into
    its values (kept in the scenario), ``start_values`` turns the scenario's start values and those
    into the ones the FMUs get (at binding)."""

    table: str
    read: Callable[[TomlTable], Any]
    start_values: Callable[[Scenario, list[StartValue]], list[StartValue]]


@dataclass(frozen=True)
class Measures:
    """What a run's metrics (``results/analysis.py``) and figures read of a loop: its columns
    (``component.variable``) and parameters (``component.parameter``). A metric whose part a loop
    does not give is None, and the run's summary says why (:func:`wip_fmu.results.analysis.unmeasured`)."""

    #: the controlled angle [rad]: max |theta_b| (over the run, after the design time, after 1 s), settling
    angle: str | None = None
    #: the actuator command [N.m]: max |u|
    torque: str | None = None
    #: the parameter [s] the windows "after T_f" start at (a design's promised convergence time)
    design_time: str | None = None
    #: the sliding variable [rad/s] and the parameter of its boundary layer: the time it enters it for good
    sliding: tuple[str, str] | None = None
    #: (an estimate, the true value) column pairs [N.m]: the RMS estimation errors after the design time
    estimates: tuple[tuple[str, str], ...] = ()
    #: the columns computed from a run (the true values of the estimates), or None
    truth: Callable[[Result, Setup], Table] | None = None
    #: max |angle - a monolithic reference's| [rad] over a run, None where the reference does not apply
    reference_error: Callable[[Result, Setup], float | None] | None = None
    #: the component whose parameters size the animation's drawing
    body: str | None = None


@dataclass(frozen=True)
class Template:
    """One closed loop: its components (instance name -> FMU file of the build), connections
    (``a.y -> b.x``) and scenario keys."""

    name: str
    description: str
    fmus: Mapping[str, str]
    connections: tuple[str, ...]
    key_tables: tuple[KeyTable, ...] = ()
    design: Design | None = None
    #: the input a ``[[disturbance]]`` without ``input`` drives
    disturbed: str | None = None
    #: the component whose parameters give a sine's ``gravity_fraction`` torque [N.m], and how
    gravity: tuple[str, Callable[[Mapping[str, Value | None]], float]] | None = None
    #: the output that says the system fell (1 once it did), for ``falls`` expectations
    ground_contact: str | None = None
    #: the roles [timing] acts by (cosim/timing.py): the plant, whose connected outputs are the
    #: measurements, and the controller, whose outputs into the plant are delayed
    plant: str = "plant"
    controller: str = "controller"
    measures: Measures = Measures()
    tables: tuple[str, ...] = field(init=False)

    def __post_init__(self) -> None:
        own = [t.name for t in self.key_tables] + ([self.design.table] if self.design else [])
        object.__setattr__(self, "tables", tuple(own))

    def system(self, fmu_dir: Path, start_values: Mapping[str, Mapping[str, Value]] | None = None) -> System:
        """This loop of the FMUs in ``fmu_dir``, with ``start_values`` by component."""
        given = start_values or {}
        components = [
            Component(name, Path(fmu_dir) / file, dict(given.get(name, {}))) for name, file in self.fmus.items()
        ]
        return System(components, [Connection.parse(text) for text in self.connections])


#: the registered templates, by the name ``[system] controller`` gives
TEMPLATES: dict[str, Template] = {}


def register(template: Template) -> Template:
    """Make ``template`` one a scenario can name."""
    if template.name in TEMPLATES:
        raise InputError(f"a system template named {template.name!r} is registered already")
    TEMPLATES[template.name] = template
    return template


def own_fmus(setup: Setup, *components: str) -> bool:
    """Whether each of ``components`` runs the FMU its template gives it (not one a scenario's
    ``[fmus]`` swapped in): what a template's computed columns and reference assume."""
    template = setup.template
    interfaces = setup.system.interfaces
    return all(
        name in interfaces and name in template.fmus and interfaces[name].model_name == Path(template.fmus[name]).stem
        for name in components
    )


def owner_of(table: str) -> Template | None:
    """The template whose own scenario table ``table`` is, if any."""
    return next((t for t in TEMPLATES.values() if table in t.tables), None)
