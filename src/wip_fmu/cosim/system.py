"""A system: named FMU instances, the connections between their ports, and the order they give.

Ports are ``component.variable``. The stepping order comes from the connection graph and the FMUs'
declared output dependencies (``ModelStructure/Outputs``), never from a hand-written list.
"""

from __future__ import annotations

from dataclasses import InitVar, dataclass, field
from graphlib import CycleError, TopologicalSorter
from pathlib import Path

from ..errors import InputError
from . import values
from .descriptions import model_description


class SystemConfigError(InputError):
    """A system that cannot be run as described: unknown port, wrong causality, algebraic loop."""


@dataclass(frozen=True)
class Port:
    component: str
    variable: str

    @classmethod
    def parse(cls, text: str) -> Port:
        component, dot, variable = text.strip().partition(".")
        if not dot or not component or not variable:
            raise SystemConfigError(f"'{text}' is not a port: write component.variable")
        return cls(component, variable)

    def __str__(self) -> str:
        return f"{self.component}.{self.variable}"


@dataclass(frozen=True)
class Connection:
    source: Port
    target: Port

    @classmethod
    def parse(cls, text: str) -> Connection:
        source, arrow, target = text.partition("->")
        if not arrow:
            raise SystemConfigError(f"'{text}' is not a connection: write a.x -> b.y")
        return cls(Port.parse(source), Port.parse(target))


@dataclass(frozen=True)
class Component:
    """One FMU instance: its name in the system, the FMU file and start values for it."""

    name: str
    fmu: Path
    start_values: dict[str, values.Value] = field(default_factory=dict)


@dataclass(frozen=True)
class VariableInfo:
    """What a configuration needs to know of one model variable."""

    causality: str  # parameter, calculatedParameter, input, output, local, independent
    variability: str  # constant, fixed, tunable, discrete, continuous
    type: str  # Real, Integer, Boolean, String, Enumeration
    start: str | None = None  # as written in the model description
    items: dict[str, int] | None = None  # an Enumeration's items, name -> value
    declared_type: str | None = None  # an Enumeration's type name
    fmi: int = 2  # the FMI version of the FMU that declares it

    @property
    def settable(self) -> bool:
        """May get a start value before initialization (FMI 2.0, section 2.2.7)."""
        return self.causality in ("parameter", "input")

    @property
    def changeable(self) -> bool:
        """May be changed between steps: an input or a tunable parameter."""
        return self.causality == "input" or (self.causality == "parameter" and self.variability == "tunable")

    @property
    def kind(self) -> values.Kind:
        return values.kind(self.type, self.fmi)

    def convert(self, value: object) -> values.Value:
        """``value`` checked and converted for this variable (:func:`values.convert`)."""
        return values.convert(self.type, value, self.items)

    def start_value(self) -> values.Value | None:
        return values.start_value(self.type, self.start, self.items)

    @classmethod
    def of(cls, variable, fmi: int = 2) -> VariableInfo:  # noqa: ANN001 - fmpy's ModelVariable
        items = declared = None
        if variable.type == "Enumeration" and variable.declaredType is not None:
            declared = variable.declaredType.name
            items = {item.name: int(item.value) for item in variable.declaredType.items}
        start = variable.start
        if isinstance(start, list):  # FMI 3.0 arrays: not moved by this master
            start = None
        return cls(variable.causality, variable.variability, variable.type, start, items, declared, fmi)


@dataclass
class Interface:
    """What the master needs of one FMU's model description."""

    model_name: str
    inputs: list[str]
    outputs: list[str]  # of every type
    feedthrough: dict[str, list[str]]  # output -> inputs it depends on
    variables: dict[str, VariableInfo]
    fmi: int = 2  # the FMI version

    @property
    def columns(self) -> list[str]:
        """The outputs recorded as results.csv columns: all but the Strings."""
        return [o for o in self.outputs if self.variables[o].kind.column]

    @property
    def strings(self) -> list[str]:
        """The String outputs (recorded in summary.json, by their changes)."""
        return [o for o in self.outputs if not self.variables[o].kind.column]

    @classmethod
    def read(cls, fmu: Path) -> Interface:
        md = model_description(fmu)
        fmi = 3 if md.fmiVersion.startswith("3") else 2
        # the ports the master moves: scalars of a type with fmiXSet/Get calls (not FMI 3.0's
        # arrays, Binary or Clock variables, which it leaves alone)
        ports = [v for v in md.modelVariables if not getattr(v, "dimensions", None) and values.movable(v.type, fmi)]
        inputs = [v.name for v in ports if v.causality == "input"]
        outputs = [v.name for v in ports if v.causality == "output"]
        feedthrough = {}
        for unknown in md.outputs:
            if unknown.variable.name not in outputs:
                continue
            deps = unknown.dependencies
            # no dependencies attribute: depends on every input (FMI 2.0, section 2.2.8)
            feedthrough[unknown.variable.name] = (
                inputs if deps is None else [d.name for d in deps if d.causality == "input"]
            )
        variables = {v.name: VariableInfo.of(v, fmi) for v in md.modelVariables}
        return cls(md.modelName, inputs, outputs, feedthrough, variables, fmi)


@dataclass
class System:
    """Components and connections, checked against the components' interfaces: each read from
    its FMU's model description, unless ``known`` holds it already (by component name)."""

    components: list[Component]
    connections: list[Connection]
    known: InitVar[dict[str, Interface] | None] = None
    interfaces: dict[str, Interface] = field(init=False)

    def __post_init__(self, known: dict[str, Interface] | None) -> None:
        names = [c.name for c in self.components]
        if len(set(names)) != len(names):
            raise SystemConfigError(f"component names must be unique: {names}")
        self.interfaces = {}
        for component in self.components:
            if known and component.name in known:
                self.interfaces[component.name] = known[component.name]
            elif not component.fmu.is_file():
                raise SystemConfigError(f"component '{component.name}': FMU file {component.fmu} not found")
            else:
                self.interfaces[component.name] = Interface.read(component.fmu)
            for name, value in component.start_values.items():
                self.check_variable(Port(component.name, name))
                try:
                    self.info(Port(component.name, name)).convert(value)
                except ValueError as error:
                    raise SystemConfigError(f"start value of {component.name}.{name}: {error}") from None
        targets: dict[Port, Port] = {}
        for connection in self.connections:
            self.check_port(connection.source, "output")
            self.check_port(connection.target, "input")
            self.check_types(connection)
            if connection.target in targets:
                raise SystemConfigError(
                    f"input {connection.target} has two sources: {targets[connection.target]} and {connection.source}"
                )
            targets[connection.target] = connection.source

    def check_variable(self, port: Port) -> None:
        if port.component not in self.interfaces:
            raise SystemConfigError(f"unknown component '{port.component}' in {port}")
        if port.variable not in self.interfaces[port.component].variables:
            raise SystemConfigError(f"component '{port.component}' has no variable '{port.variable}'")

    def check_port(self, port: Port, causality: str) -> None:
        self.check_variable(port)
        ports = (
            self.interfaces[port.component].inputs if causality == "input" else self.interfaces[port.component].outputs
        )
        if port.variable not in ports:
            raise SystemConfigError(f"{port} is not an {causality}")

    def info(self, port: Port) -> VariableInfo:
        return self.interfaces[port.component].variables[port.variable]

    def start_value(self, port: Port) -> values.Value | None:
        """The value ``port`` starts a run with: the system's start value, else the FMU's."""
        component = next(c for c in self.components if c.name == port.component)
        value = component.start_values.get(port.variable)
        return value if value is not None else self.info(port).start_value()

    def check_types(self, connection: Connection) -> None:
        """A connection joins ports of one type (FMI 2.0 has no conversion, nor does this master);
        an Enumeration's source may take only values its target has."""
        source, target = self.info(connection.source), self.info(connection.target)
        if not values.joinable(source.type, target.type):
            raise SystemConfigError(
                f"connection {connection.source} -> {connection.target}: {connection.source} is "
                f"{values.named(source.type)} output, {connection.target} {values.named(target.type)} input; "
                "connect ports of one type"
            )
        if source.type == "Enumeration" and source.items is not None and target.items is not None:
            missing = sorted(set(source.items.values()) - set(target.items.values()))
            if missing:
                raise SystemConfigError(
                    f"connection {connection.source} -> {connection.target}: {connection.source} "
                    f"({source.declared_type}) can take {', '.join(map(str, missing))}, which {connection.target} "
                    f"({target.declared_type}) does not have"
                )

    def check_source(self, port: Port) -> None:
        """A function of time (a disturbance) drives a Real input."""
        self.check_port(port, "input")
        if not values.joinable(self.info(port).type, "Real"):
            kind = values.named(self.info(port).type)
            raise SystemConfigError(f"{port} is {kind} input; a function of time drives a Real input")

    def port_graph(self) -> dict[Port, set[Port]]:
        """Each port -> the ports it needs first: an input needs its source, an output the inputs it depends on."""
        graph: dict[Port, set[Port]] = {}
        for name, interface in self.interfaces.items():
            for out, deps in interface.feedthrough.items():
                graph[Port(name, out)] = {Port(name, d) for d in deps}
            for inp in interface.inputs:
                graph.setdefault(Port(name, inp), set())
        for connection in self.connections:
            graph[connection.target].add(connection.source)
        return graph

    def port_order(self) -> list[Port]:
        """Ports in an order where each comes after what it needs, the ports of one component and
        one kind (inputs or outputs) kept together where the order allows, so that a master moves
        them in one call; an algebraic loop is an error."""
        sorter = TopologicalSorter(self.port_graph())
        try:
            sorter.prepare()
        except CycleError as error:
            loop = " -> ".join(str(p) for p in reversed(error.args[1]))
            raise SystemConfigError(f"algebraic loop (direct feedthrough all around): {loop}") from None

        def group(port: Port) -> tuple[str, bool]:
            return port.component, port.variable in self.interfaces[port.component].outputs

        left: dict[tuple[str, bool], int] = {}  # ports of each group not yet placed
        for port in self.port_graph():
            left[group(port)] = left.get(group(port), 0) + 1
        order: list[Port] = []
        ready: list[Port] = []
        while sorter.is_active():
            ready += sorter.get_ready()
            groups: dict[tuple[str, bool], list[Port]] = {}
            for port in ready:
                groups.setdefault(group(port), []).append(port)
            # a group with all its ports ready first (one call moves them all), outputs before
            # inputs (reading unlocks more), then the largest
            current = min(groups, key=lambda g: (len(groups[g]) < left[g], not g[1], -len(groups[g])))
            batch = groups[current]
            left[current] -= len(batch)
            ready = [p for p in ready if group(p) != current]
            order += batch
            sorter.done(*batch)
        return order

    def step_order(self) -> list[str]:
        """The components in the order values flow through them (the results' columns, the exports).

        A connection a.y -> b.x is strong when b.x feeds through to an output of b that is itself
        connected: b must then come after a. The others are weak, and are kept where they close no
        cycle; the weak ones left out are where the loop is cut.
        """
        self.port_order()  # an algebraic loop is reported at the port level
        connected = {c.source for c in self.connections}
        names = [c.name for c in self.components]
        edges: dict[str, set[str]] = {name: set() for name in names}  # component -> its predecessors
        weak = []
        for connection in self.connections:
            a, b = connection.source.component, connection.target.component
            if a == b:
                continue
            feeds = self.interfaces[b].feedthrough
            if any(connection.target.variable in feeds[out] and Port(b, out) in connected for out in feeds):
                edges[b].add(a)
            else:
                weak.append((a, b))
        for a, b in weak:
            edges[b].add(a)
            try:
                TopologicalSorter(edges).prepare()
            except CycleError:
                edges[b].discard(a)
        return list(TopologicalSorter(edges).static_order())
