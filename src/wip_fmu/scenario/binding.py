"""Binding: a scenario checked against its FMUs and built into the :class:`Setup` the master runs."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from ..cosim.events import Event
from ..cosim.master import simulate
from ..cosim.pacing import Pacer
from ..cosim.result import Result
from ..cosim.settings import Settings
from ..cosim.slave import FmuError, Slave, open_slave
from ..cosim.snapshot import Checkpoints, Snapshot
from ..cosim.system import Component, Connection, Interface, Port, System, SystemConfigError, VariableInfo
from ..cosim.timing import Timing
from ..cosim.values import Value
from ..model import disturbances as dist
from ..suggest import did_you_mean
from ..systems import TEMPLATES, Template
from .reader import ScenarioError
from .specs import Scenario


@dataclass
class Setup:
    """A scenario bound to FMUs: everything the master needs, checked."""

    scenario: Scenario
    system: System
    settings: Settings
    sources: dict[str, Callable[[float], float]]
    events: list[Event]
    timing: Timing | None = None  # the scenario's [timing], on this system's connections
    #: the instances the check opened, reset, for the next run to take (``bind(..., keep=True)``)
    checked: dict[str, Slave] = field(default_factory=dict)

    def parameters(self, component: str) -> dict[str, Value | None]:
        """The component's parameter values for this run: the FMU's start values and the scenario's."""
        return parameters(self.system, component)

    def parameter(self, name: str | None) -> Value | None:
        """Parameter ``component.parameter`` for this run; None when ``name`` is, or its component
        is not in the system."""
        if name is None:
            return None
        component, variable = name.split(".", 1)
        return self.parameters(component).get(variable) if component in self.system.interfaces else None

    @property
    def template(self) -> Template:
        """The system template the scenario names."""
        return TEMPLATES[self.scenario.template]

    def run(
        self,
        progress: Callable[[float], None] | None = None,
        pacer: Pacer | None = None,
        checkpoints: Checkpoints | None = None,
        resume: Snapshot | None = None,
    ) -> Result:
        """Simulate this setup with the master: the recorded columns and how the run ended
        (``pacer``: paced to the wall clock, see :mod:`wip_fmu.cosim.pacing`; ``checkpoints``: a
        snapshot of the whole system every so many steps, in memory; ``resume``: go on from one,
        see :mod:`wip_fmu.cosim.snapshot`). The instances the check kept are taken first (each FMU
        opened once for a check and a run)."""
        try:
            return simulate(
                self.system, self.settings, self.sources, self.events, progress, self._open, pacer, self.timing,
                checkpoints, resume,
            )  # fmt: skip
        finally:
            self.release()

    def _open(self, fmu: Path, name: str) -> Slave:
        kept = self.checked.pop(name, None)
        if kept is not None and kept.path == Path(fmu):
            return kept
        if kept is not None:
            kept.free()
        return open_slave(fmu, name)

    def release(self) -> None:
        """Free the instances the check kept and no run took."""
        while self.checked:
            self.checked.popitem()[1].free()

    def __enter__(self) -> Setup:
        return self

    def __exit__(self, *_: object) -> None:
        self.release()


def parameters(system: System, component: str) -> dict[str, Value | None]:
    """A component's parameter values in ``system``: its FMU's start values and the ones given."""
    info = system.interfaces[component].variables
    values = {name: v.start_value() for name, v in info.items() if v.causality == "parameter"}
    values.update(next(c for c in system.components if c.name == component).start_values)
    return values


def bind(scenario: Scenario, fmu_dir: str | Path, keep: bool = False) -> Setup:
    """Check ``scenario`` against the FMUs (those it names, the others from ``fmu_dir``) and build the
    system. ``keep``: the instances the check opened stay, reset, for the setup's next run to take
    (use the setup as a context manager, or call ``release()``, to free them if it never runs)."""
    binding = _Binding(scenario, Path(fmu_dir))
    start_values, keys = binding.start_values()
    system = binding.system(start_values)
    sources = binding.sources(system)
    events = binding.events()
    binding.check_expectations(set(sources))
    timing = binding.timing(system)
    setup = Setup(scenario, system, scenario.settings, sources, events, timing)
    try:
        _offer_values(setup, keys, keep)
    except BaseException:
        setup.release()
        raise
    return setup


class _Binding:
    """One scenario against its template's FMUs and its own: each model description read once,
    then each part of the scenario checked against them (every refusal names the scenario's key)."""

    def __init__(self, scenario: Scenario, fmu_dir: Path) -> None:
        self.scenario, self.file = scenario, scenario.path
        self.template = TEMPLATES[scenario.template]
        defaults = self.template.fmus
        self.names = [*defaults, *scenario.added]
        self.fmus = {name: scenario.fmus.get(name, fmu_dir / defaults.get(name, "")) for name in self.names}
        self.interfaces = {}
        for name, fmu in self.fmus.items():
            if not fmu.is_file():
                raise ScenarioError(f"{self.file}: system: FMU of '{name}' not found: {fmu} (run `wip-fmu build`)")
            try:
                self.interfaces[name] = Interface.read(fmu)
            except Exception as error:  # noqa: BLE001 - fmpy raises several kinds on a broken FMU
                raise ScenarioError(
                    f"{self.file}: system: {name}: cannot read the model description of {fmu}: {error}"
                ) from None
        for name, interface in self.interfaces.items():
            if name not in scenario.fmus and interface.fmi != scenario.fmi:
                raise ScenarioError(
                    f"{self.file}: system: {self.fmus[name]} ('{name}') is an FMI {interface.fmi}.0 FMU, and the run "
                    f"is on FMI {scenario.fmi}.0 FMUs ([system] fmi or --fmi): build them with "
                    f"`wip-fmu build --fmi {scenario.fmi}`"
                )

    def check(self, key: str, port: Port, need: str) -> VariableInfo:
        """The variable ``port``, if it is what ``need`` asks: settable, changeable or an input."""
        file = self.file
        if port.component not in self.interfaces:
            hint = did_you_mean(port.component, self.names)
            raise ScenarioError(
                f"{file}: {key}: unknown component '{port.component}'{hint} (have: {', '.join(self.names)})"
            )
        info = self.interfaces[port.component].variables.get(port.variable)
        model = self.interfaces[port.component].model_name
        if info is None:
            variables = self.interfaces[port.component].variables
            hint = did_you_mean(port.variable, variables)
            if not hint and key.startswith(f"{port.component}."):  # its table was written for another FMU
                parameters = ", ".join(sorted(name for name, v in variables.items() if v.causality == "parameter"))
                hint = f" (its [{port.component}] table is not for {model}, whose parameters are {parameters})"
            raise ScenarioError(f"{file}: {key}: {model} ('{port.component}') has no variable '{port.variable}'{hint}")
        if need == "settable" and not info.settable:
            raise ScenarioError(f"{file}: {key}: {port} is an {info.causality}, not a parameter or an input")
        if need == "changeable" and not info.changeable:
            kind = f"a {info.variability} {info.causality}"
            raise ScenarioError(f"{file}: {key}: {port} is {kind}: events change inputs and tunable parameters")
        if need == "input" and info.causality != "input":
            raise ScenarioError(f"{file}: {key}: {port} is an {info.causality}, not an input")
        return info

    def start_values(self) -> tuple[dict[str, dict[str, Value]], dict[Port, str]]:
        """The start values by component, converted for their variables, and where each was given."""
        start_values: dict[str, dict[str, Value]] = {name: {} for name in self.names}
        keys: dict[Port, str] = {}
        given = list(self.scenario.start_values)
        if self.template.design is not None:
            given = self.template.design.start_values(self.scenario, given)
        for start in given:
            port = Port(start.component, start.variable)
            info = self.check(start.key, port, "settable")
            try:
                start_values[start.component][start.variable] = info.convert(start.value)
            except ValueError as error:
                raise ScenarioError(f"{self.file}: {start.key}: {port} {error}") from None
            keys[port] = start.key
        return start_values, keys

    def system(self, start_values: dict[str, dict[str, Value]]) -> System:
        """The template's connections less ``disconnect``, plus ``connect``, as a checked system."""
        connections = list(self.template.connections)
        for text in self.scenario.disconnect:
            wanted = Connection.parse(text)
            kept = [c for c in connections if Connection.parse(c) != wanted]
            if len(kept) == len(connections):
                raise ScenarioError(f"{self.file}: system.disconnect: '{text}' is not one of the default connections")
            connections = kept
        connections += self.scenario.connect
        try:
            system = System(
                [Component(name, self.fmus[name], start_values[name]) for name in self.names],
                [Connection.parse(text) for text in connections],
                self.interfaces,  # each model description read once
            )
            system.port_order()
        except SystemConfigError as error:
            raise ScenarioError(f"{self.file}: system: {error}") from None
        return system

    def sources(self, system: System) -> dict[str, Callable[[float], float]]:
        """The disturbances, summed per input port; a sine's ``gravity_fraction`` in the template's
        gravity torque (the plant's m_b g l)."""
        file, targets = self.file, {c.target for c in system.connections}
        components: dict[Port, list[dist.Component]] = {}
        for spec in self.scenario.disturbances:
            self.check(f"{spec.key}.input", spec.port, "input")
            try:
                system.check_source(spec.port)
            except SystemConfigError as error:
                raise ScenarioError(f"{file}: {spec.key}.input: {error}") from None
            if spec.port in targets:
                raise ScenarioError(f"{file}: {spec.key}.input: {spec.port} is already driven by a connection")
            component = spec.component
            if component is None:
                if self.template.gravity is None:
                    raise ScenarioError(
                        f"{file}: {spec.key}.gravity_fraction: the {self.template.name} loop has no gravity torque;"
                        " give amplitude instead"
                    )
                owner, torque_of = self.template.gravity
                try:
                    torque = torque_of(parameters(system, owner))
                except KeyError as missing:
                    raise ScenarioError(
                        f"{file}: {spec.key}.gravity_fraction: the {owner} has no {missing.args[0]};"
                        " give amplitude instead"
                    ) from None
                assert spec.gravity_fraction is not None  # a sine without amplitude has one (loading)
                component = dist.Sine(spec.gravity_fraction * torque, **spec.sine)
            reason = dist.unresolved(component, self.scenario.settings.step)
            if reason is not None:
                raise ScenarioError(f"{file}: {spec.key}: {reason}")
            components.setdefault(spec.port, []).append(component)
        return {str(port): dist.Sum(tuple(parts)) for port, parts in components.items()}

    def events(self) -> list[Event]:
        """The events, their values converted; an override with a duration is released after it."""
        events: list[Event] = []
        for change in self.scenario.events:
            variable = self.check(f"{change.key}.set", change.port, "changeable")
            if change.duration is not None and variable.causality != "input":
                raise ScenarioError(f"{self.file}: {change.key}.duration: only an input override has a duration")
            try:
                value = variable.convert(change.value)
            except ValueError as error:
                raise ScenarioError(f"{self.file}: {change.key}.value: {change.port} {error}") from None
            events.append(Event(change.time, change.port, value))
            if change.duration is not None:
                events.append(Event(change.time + change.duration, change.port, None))
        return events

    def timing(self, system: System) -> Timing | None:
        """The scenario's [timing] on ``system`` (None: none): the delay on the connections that carry
        the controller's outputs into the plant, the jitter on every output of the plant that a
        connection carries (a measurement), each quantization on one of them, by the template's roles."""
        spec, file = self.scenario.timing, self.scenario.path
        if spec.delay == 0.0 and spec.jitter == 0.0 and not spec.quantization:
            return None
        step = self.scenario.settings.step  # the run's (a command line may change it)
        if spec.jitter > step:
            raise ScenarioError(f"{file}: timing.jitter: must be at most the step ({step:g} s), got {spec.jitter:g}")
        plant, controller = self.template.plant, self.template.controller
        delayed = frozenset(
            c.target for c in system.connections if c.source.component == controller and c.target.component == plant
        )
        if spec.delay > 0.0 and not delayed:
            raise ScenarioError(
                f"{file}: timing.delay: no connection carries the outputs of '{controller}' into '{plant}'"
            )
        measured = {c.source for c in system.connections if c.source.component == plant}
        quantization = {}
        for text, resolution, key in spec.quantization:
            try:
                port = Port.parse(text)
            except SystemConfigError as error:
                raise ScenarioError(f"{file}: {key}: {error}") from None
            if port not in measured or system.info(port).type not in ("Real", "Float64"):
                names = ", ".join(sorted(str(p) for p in measured))
                raise ScenarioError(
                    f"{file}: {key}: not a measured output: quantization acts on the outputs of '{plant}' "
                    f"that a connection carries ({names})"
                )
            quantization[port] = resolution
        return Timing(spec.delay, delayed, quantization, spec.jitter, spec.seed, frozenset(measured))

    def check_expectations(self, disturbed: set[str]) -> None:
        """Each expectation bounds a recorded column (or asks for a fall the template can tell)."""
        file, names, interfaces = self.file, self.names, self.interfaces
        recorded = {f"{n}.{o}" for n in names for o in interfaces[n].columns} | disturbed
        texts = {f"{n}.{o}" for n in names for o in interfaces[n].strings}
        ground = self.template.ground_contact
        for expectation in self.scenario.expectations:
            if expectation.falls and (ground is None or ground not in recorded):
                what = f"no output {ground.split('.')[1]}" if ground else "no output"
                raise ScenarioError(f"{file}: {expectation.key}.falls: the plant has {what} to tell a fall by")
            if expectation.variable in texts:
                raise ScenarioError(
                    f"{file}: {expectation.key}.variable: '{expectation.variable}' is a String output "
                    "(recorded in summary.json, not as a column): expectations bound numbers"
                )
            if expectation.variable is not None and expectation.variable not in recorded:
                raise ScenarioError(
                    f"{file}: {expectation.key}.variable: '{expectation.variable}' is not recorded"
                    f"{did_you_mean(expectation.variable, recorded)} (outputs of the components and the disturbed "
                    "inputs are)"
                )


def _offer_values(setup: Setup, keys: dict[Port, str], keep: bool) -> None:
    """Give every value the run will set to the FMU it is for, before anything runs: its start
    values, its initialization, one step of the run's step size, its events' values. Each FMU
    refuses what its own rules refuse (the rules live in the FMUs only), and the refusal names the
    scenario's key. ``keep``: each instance, reset, into ``setup.checked`` (one that does not reset
    is freed: the run opens another)."""
    file, settings = setup.scenario.path, setup.settings
    for component in setup.system.components:
        events = [e for e in setup.scenario.events if e.port.component == component.name]
        try:
            slave = open_slave(component.fmu, component.name)
        except FmuError as error:
            raise ScenarioError(f"{file}: {component.name}: {error.log[-1] if error.log else error}") from None
        key = component.name
        try:
            for variable, value in component.start_values.items():
                key = keys.get(Port(component.name, variable), f"{component.name}.{variable}")
                slave.set({variable: value})
            key = component.name
            slave.setup(settings.start, settings.stop)
            slave.enter_initialization()
            slave.exit_initialization()
            key = "simulation.step"  # one step: the FMU's limits on a step (a discard is no mistake)
            slave.step(settings.start, settings.step)
            for event in sorted(events, key=lambda e: e.time):
                key, slave.time = f"{event.key}.value", event.time
                slave.set({event.port.variable: event.value})
        except FmuError as error:
            slave.free()
            reason = error.log[-1] if error.log else str(error)
            raise ScenarioError(f"{file}: {key}: {reason}") from None
        except BaseException:
            slave.free()
            raise
        if keep:
            try:
                slave.reset()
                setup.checked[component.name] = slave
                continue
            except FmuError:
                pass
        slave.free()
