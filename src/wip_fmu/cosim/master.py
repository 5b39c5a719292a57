"""The co-simulation master: initialization in dependency order, then Gauss-Seidel or Jacobi steps
on an integer time base, honouring every FMU status.

It follows the FMI 2.0 calling sequence: instantiate, start values, setupExperiment,
initialization mode (inputs set and outputs read in dependency order), then per step:

* ``gauss-seidel``: every FMU steps from t to t + h on the inputs it was given at t, then the
  values at t + h are exchanged in the dependency order of the ports (an output is read after
  the inputs it depends on are set), so each input at t + h is the value of its source at
  t + h, direct feedthrough included;
* ``jacobi``: every input is set from the outputs read at the last point, every FMU steps,
  every output is read (what libcosim and Ecos do).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from .exchange import BoundSlave, Exchange, Source, exchange_order, plan_sources, port_runs
from .recording import Rows, Table
from .slave import FmuError, Slave, open_slave
from .system import Port, System, SystemConfigError
from .values import Value, from_c


@dataclass(frozen=True)
class Event:
    """At ``time`` [s], before the step that starts there, set ``port`` to ``value``.

    An input that a connection or a source drives is overridden: it keeps ``value`` until an
    event with ``value`` None releases it. A parameter, or an input nothing drives, is set
    (``value`` None sets such an input back to its start value).
    """

    time: float
    port: Port
    value: Value | None


ALGORITHMS = ("gauss-seidel", "jacobi")
#: the most communication steps a run may take (about an hour at 35 us per step)
MAX_STEPS = 10**8


@dataclass(frozen=True)
class Settings:
    """When and how a run steps: times in s. :meth:`problem` holds every rule they must meet."""

    start: float = 0.0
    stop: float = 10.0
    step: float = 1e-4
    output_interval: float | None = None  # None: every step
    algorithm: str = "gauss-seidel"  # or "jacobi"

    def problem(self) -> tuple[str, str] | None:
        """The first rule these settings break, as (field, reason), or None."""
        if self.algorithm not in ALGORITHMS:
            return "algorithm", f"must be one of {', '.join(ALGORITHMS)}, got {self.algorithm!r}"
        for name in ("start", "stop", "step"):
            if not math.isfinite(getattr(self, name)):
                return name, f"must be finite, got {getattr(self, name)}"
        if self.stop <= self.start:
            return "stop", f"must be after the start ({self.start:g} s), got {self.stop:g}"
        if not self.step > 0:
            return "step", f"must be > 0, got {self.step:g}"
        if self.step > self.stop - self.start:
            return "step", f"is longer than the run ({self.stop - self.start:g} s), got {self.step:g}"
        steps = (self.stop - self.start) / self.step
        if not steps <= MAX_STEPS:
            return "step", f"{self.step:g} s makes {steps:.3g} steps from start to stop; the limit is {MAX_STEPS:.0e}"
        interval = self.output_interval
        if interval is not None and not (math.isfinite(interval) and interval >= self.step):
            return "output_interval", f"must be >= step ({self.step:g} s), got {self.output_interval:g}"
        return None

    def with_step(self, step: float) -> Settings:
        """These settings with another step; an output interval finer than it is dropped (every step)."""
        interval = self.output_interval if self.output_interval is None or self.output_interval >= step else None
        return replace(self, step=step, output_interval=interval)

    @property
    def every(self) -> int:
        """Steps between recorded points."""
        return 1 if self.output_interval is None else max(1, round(self.output_interval / self.step))


@dataclass
class Result:
    """Recorded columns (``time`` and ``component.variable``) and how the run ended."""

    columns: list[str]
    data: np.ndarray
    status: str  # "completed", "discarded" (a clean stop, e.g. the body on the ground), "error"
    message: str = ""
    stop_time: float = 0.0
    guids: dict[str, str] = field(default_factory=dict)
    #: the component whose step was discarded, and its outputs read after the discard
    stopped_by: str | None = None
    final: dict[str, float | int | str] = field(default_factory=dict)
    #: each String output's value at the first recorded point and at each recorded point it changed:
    #: ``component.variable`` -> [(time [s], value), ...] (a String is not a results.csv column)
    strings: dict[str, list[tuple[float, str]]] = field(default_factory=dict)

    @property
    def complete(self) -> bool:
        return self.status == "completed"

    @property
    def table(self) -> Table:
        """The recorded rows as a :class:`~wip_fmu.cosim.recording.Table` (read a chunk at a time)."""
        return Table(self.columns, [self.data])

    def __getitem__(self, column: str) -> np.ndarray:
        """One column; from a long run's file-mapped rows, a copy (and the map's pages given back)."""
        return self.table[column]


def simulate(
    system: System,
    settings: Settings,
    sources: dict[str, Source] | None = None,
    events: list[Event] | None = None,
    progress: Callable[[float], None] | None = None,
) -> Result:
    """Run ``system`` from ``settings.start`` to ``settings.stop``; ``sources`` maps input ports
    (``component.variable``) to functions of time."""
    problem = settings.problem()
    if problem is not None:
        raise ValueError(f"settings: {problem[0]}: {problem[1]}")
    sources = {Port.parse(k): v for k, v in (sources or {}).items()}
    for port in sources:
        system.check_source(port)
    events = sorted((_checked(system, event) for event in events or []), key=lambda e: e.time)
    whole, last = communication_steps(settings)
    n_steps = whole + (last > 0.0)
    every = settings.every

    order = system.step_order() if settings.algorithm == "gauss-seidel" else [c.name for c in system.components]
    by_name = {c.name: c for c in system.components}
    links = {c.target: c.source for c in system.connections}
    bound: dict[str, BoundSlave] = {}
    slaves: list[Slave] = []
    columns: list[str] = ["time"]
    rows = Rows(1)
    try:
        fed = links.keys() | sources.keys()
        driven = {n: {v for v in system.interfaces[n].inputs if Port(n, v) in fed} for n in order}
        runs = port_runs(exchange_order(system, driven, set(links.values())), system)
        for name in order:
            slave = open_slave(by_name[name].fmu, name)
            slaves.append(slave)
            interface = system.interfaces[name]
            moved = {
                action: [v for c, a, _, names in runs if c == name and a == action for v in names]
                for action in ("set", "get")
            }
            kinds = {v: interface.variables[v].kind for v in [*interface.inputs, *interface.outputs]}
            bound[name] = BoundSlave(slave, moved["set"], interface.outputs, moved["get"], kinds)
        exchange = Exchange([])
        for name, action, kind, variables in runs:
            b = bound[name]
            channel = b.channels[kind]
            start = (channel.inputs if action == "set" else channel.outputs).index(variables[0])
            exchange.runs.append((b, channel, action, start, len(variables)))
        columns = ["time"] + [f"{n}.{o}" for n in order for o in system.interfaces[n].columns]
        columns += [str(p) for p in sources]
        overrides: dict[Port, Value] = {}
        plan_sources(bound, links, sources, overrides)
        exchange.plan()
        chain = [bound[name] for name in order]
        rows = Rows(len(columns))
        strings: dict[str, list[tuple[float, str]]] = {}
        record = _recorder(system, order, bound, sources, overrides, rows, strings)

        t0 = settings.start
        for name in order:
            slave = bound[name].slave
            if by_name[name].start_values:
                slave.set(by_name[name].start_values)
            slave.setup(t0, settings.stop)
            slave.enter_initialization()
        exchange(t0)  # in initialization mode: the same dependency order
        for name in order:
            bound[name].slave.exit_initialization()
            bound[name].pull(t0)
        record(t0)

        status, message, next_event, stop_time = "completed", "", 0, t0
        stopped_by, final = None, {}
        jacobi = settings.algorithm == "jacobi"
        for k in range(n_steps):
            t = t0 + k * settings.step
            h = settings.step if k < whole else last
            replanned: set[str] = set()
            while next_event < len(events) and events[next_event].time <= t + 0.5 * settings.step:
                event = events[next_event]
                next_event += 1
                if event.port in links or event.port in sources:
                    if event.value is None:
                        overrides.pop(event.port, None)
                    else:
                        overrides[event.port] = event.value
                    plan_sources(bound, links, sources, overrides)
                    exchange.plan()
                    replanned.add(event.port.component)
                else:
                    value = event.value
                    if value is None:  # an input nothing drives, released: back to its start value
                        value = by_name[event.port.component].start_values.get(event.port.variable)
                        if value is None:
                            value = system.interfaces[event.port.component].variables[event.port.variable].start_value()
                    slave = bound[event.port.component].slave
                    slave.time = t
                    slave.set({event.port.variable: value})
            full = (k + 1) % every == 0 or k + 1 == n_steps
            t_next = t0 + (k + 1) * settings.step if k < whole else settings.stop
            failed = None
            if jacobi:
                for b in chain:
                    b.push(t)
                for b in chain:
                    if not b.step(t, h):
                        failed = b
                        break
                if failed is None:
                    for b in chain:
                        b.pull(t_next, full)
            else:
                for name in replanned:  # an override that starts or ends at t
                    bound[name].push(t)
                for b in chain:
                    if not b.step(t, h):
                        failed = b
                        break
                if failed is None:
                    exchange(t_next)
                    if full:
                        for b in chain:
                            b.pull_rest(t_next)
            if failed is not None:
                status, stopped_by = "discarded", failed.slave.name
                log = failed.slave.log
                message = f"{failed.slave.name}: {log[-1] if log else 'fmi2DoStep returned discard'}"
                failed.pull(t)  # allowed after a discarded step: how the component stopped
                final = {f"{stopped_by}.{o}": value for o, value in failed.values().items()}
                break
            stop_time = t_next
            if full:
                record(stop_time)
            if progress is not None and k % 1000 == 0:
                progress(t)
        guids = {n: bound[n].slave.description.guid for n in order}
        return Result(columns, rows.array(), status, message, stop_time, guids, stopped_by, final, strings)
    except FmuError as error:
        guids = {n: b.slave.description.guid for n, b in bound.items()}
        return Result(columns, rows.array(), "error", str(error), error.time, guids, strings=strings)
    finally:
        for slave in slaves:
            try:
                slave.terminate()
            except FmuError:
                pass
            slave.free()


def _checked(system: System, event: Event) -> Event:
    """``event`` with its value converted for its variable's type (SystemConfigError if it cannot be)."""
    system.check_variable(event.port)
    if event.value is None:
        return event
    try:
        return replace(event, value=system.info(event.port).convert(event.value))
    except ValueError as error:
        raise SystemConfigError(f"event at t = {event.time:g} s: {event.port} {error}") from None


def communication_steps(settings: Settings) -> tuple[int, float]:
    """How many whole steps fit from start to stop, and the length of a last, shorter step that
    reaches stop exactly (0 when the span is a whole number of steps, to 1e-9 relative)."""
    span = settings.stop - settings.start
    whole = round(span / settings.step)
    if abs(whole * settings.step - span) <= 1e-9 * span:
        return whole, 0.0
    whole = math.floor(span / settings.step)
    return whole, span - whole * settings.step


def _recorder(system, order, bound, sources, overrides, rows, strings):  # noqa: ANN001, ANN202
    """record(t): one row of the outputs recorded as columns (the FMU's order; each run of outputs
    of one kind read from its array in one go) and the sources; a String output's value in
    ``strings`` where it changed."""
    segments = []  # (array, [indices]) in column order
    texts = []  # (array, index, the column's changes)
    for name in order:
        b, interface = bound[name], system.interfaces[name]
        for output in interface.columns:
            channel, i = b.channel(output)
            if segments and segments[-1][0] is channel.out_values:
                segments[-1][1].append(i)
            else:
                segments.append((channel.out_values, [i]))
        for output in interface.strings:
            channel, i = b.channel(output)
            texts.append((channel.out_values, i, strings.setdefault(f"{name}.{output}", [])))

    def record(t):
        values = [t]
        for array, indices in segments:
            values.extend([array[i] for i in indices])
        values.extend(overrides[port] if port in overrides else fn(t) for port, fn in sources.items())
        rows.append(values)
        for array, i, changes in texts:
            text = from_c(array[i])
            if not changes or changes[-1][1] != text:
                changes.append((t, text))

    return record
