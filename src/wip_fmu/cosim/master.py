"""The co-simulation master: initialization in dependency order, then Gauss-Seidel or Jacobi steps
on an integer time base, honouring every FMU status.

It follows the FMI 2.0 calling sequence: instantiate, start values, setupExperiment,
initialization mode (inputs set and outputs read in dependency order), then per step
set inputs -> doStep -> get outputs, never a get after a set without a doStep in between.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from fmpy.fmi2 import fmi2Real

from .slave import FmuError, Slave
from .system import Port, System

#: An external input: a function of time [s] -> value, set before each step (e.g. a disturbance).
Source = Callable[[float], float]


@dataclass(frozen=True)
class Event:
    """At ``time`` [s], before the step that starts there, set ``port`` to ``value``.

    An input that a connection or a source drives is overridden: it keeps ``value`` until an
    event with ``value`` None releases it. A parameter, or an input nothing drives, is set
    (``value`` None sets such an input back to its start value).
    """

    time: float
    port: Port
    value: float | None


@dataclass(frozen=True)
class Settings:
    start: float = 0.0
    stop: float = 10.0
    step: float = 1e-4
    output_interval: float | None = None  # None: every step
    algorithm: str = "gauss-seidel"  # or "jacobi"


@dataclass
class Result:
    """Recorded columns (``time`` and ``component.variable``) and how the run ended."""

    columns: list[str]
    data: np.ndarray
    status: str  # "completed", "discarded" (a clean stop, e.g. the body on the ground), "error"
    message: str = ""
    stop_time: float = 0.0
    guids: dict[str, str] = field(default_factory=dict)

    @property
    def complete(self) -> bool:
        return self.status == "completed"

    def __getitem__(self, column: str) -> np.ndarray:
        return self.data[:, self.columns.index(column)]


class _Bound:
    """One slave with its input and output value arrays prepared once."""

    def __init__(self, slave: Slave, inputs: list[str], outputs: list[str]) -> None:
        self.slave = slave
        self.inputs, self.outputs = inputs, outputs
        self.in_refs = slave.value_references(inputs)
        self.out_refs = slave.value_references(outputs)
        self.in_values = (fmi2Real * len(inputs))()
        self.out_values = (fmi2Real * len(outputs))()

    def push(self) -> None:
        if self.inputs:
            self.slave.set_reals(self.in_refs, self.in_values)

    def pull(self) -> None:
        if self.outputs:
            self.slave.get_reals(self.out_refs, self.out_values)


def simulate(
    system: System,
    settings: Settings,
    sources: dict[str, Source] | None = None,
    events: list[Event] | None = None,
    progress: Callable[[float], None] | None = None,
) -> Result:
    """Run ``system`` from ``settings.start`` to ``settings.stop``; ``sources`` maps input ports
    (``component.variable``) to functions of time."""
    if settings.step <= 0 or settings.stop <= settings.start:
        raise ValueError(
            f"need step > 0 and stop > start, got step {settings.step}, start {settings.start}, stop {settings.stop}"
        )
    if settings.algorithm not in ("gauss-seidel", "jacobi"):
        raise ValueError(f"unknown algorithm '{settings.algorithm}': gauss-seidel or jacobi")
    sources = {Port.parse(k): v for k, v in (sources or {}).items()}
    for port in sources:
        system.check_port(port, "input")
    events = sorted(events or [], key=lambda e: e.time)
    whole, last = communication_steps(settings)
    n_steps = whole + (last > 0.0)
    every = 1 if settings.output_interval is None else max(1, round(settings.output_interval / settings.step))

    # where each input's value comes from: (component index, output index) or a source
    order = system.step_order() if settings.algorithm == "gauss-seidel" else [c.name for c in system.components]
    by_name = {c.name: c for c in system.components}
    links = {c.target: c.source for c in system.connections}
    bound: dict[str, _Bound] = {}
    slaves: list[Slave] = []
    columns: list[str] = ["time"]
    rows = np.empty((0, 1))
    recorded = 0  # rows written so far
    try:
        for name in order:
            slave = Slave(by_name[name].fmu, name)
            slaves.append(slave)
            interface = system.interfaces[name]
            driven = [v for v in interface.inputs if Port(name, v) in links or Port(name, v) in sources]
            bound[name] = _Bound(slave, driven, interface.outputs)
        columns = ["time"] + [f"{n}.{o}" for n in order for o in bound[n].outputs] + [str(p) for p in sources]
        overrides: dict[Port, float] = {}
        feeds = _feeds(order, bound, links, sources, overrides)
        rows = np.empty((whole // every + 2, len(columns)))
        record = _recorder(order, bound, sources, overrides, rows)

        t0 = settings.start
        for name in order:
            slave = bound[name].slave
            if by_name[name].start_values:
                slave.set(by_name[name].start_values)
            slave.setup(t0, settings.stop)
            slave.enter_initialization()
        _initialize(system, bound, links, sources, t0)
        for name in order:
            bound[name].slave.exit_initialization()
            bound[name].pull()
        record(0, t0)
        recorded = 1

        status, message, next_event, stop_time = "completed", "", 0, t0
        for k in range(n_steps):
            t = t0 + k * settings.step
            h = settings.step if k < whole else last
            while next_event < len(events) and events[next_event].time <= t + 0.5 * settings.step:
                event = events[next_event]
                next_event += 1
                if event.port in links or event.port in sources:
                    if event.value is None:
                        overrides.pop(event.port, None)
                    else:
                        overrides[event.port] = event.value
                    feeds = _feeds(order, bound, links, sources, overrides)
                else:
                    value = event.value
                    if value is None:  # an input nothing drives, released: back to its start value
                        value = by_name[event.port.component].start_values.get(event.port.variable)
                        if value is None:
                            value = system.interfaces[event.port.component].variables[event.port.variable].start_value()
                    bound[event.port.component].slave.set({event.port.variable: value})
            if settings.algorithm == "jacobi":
                for name in order:
                    feeds[name](t)
                    bound[name].push()
                stepped = [bound[name].slave.step(t, h) for name in order]
                failed = [name for name, ok in zip(order, stepped) if not ok]
                for name in order:
                    bound[name].pull()
            else:
                failed = []
                for name in order:
                    feeds[name](t)
                    bound[name].push()
                    if not bound[name].slave.step(t, h):
                        failed.append(name)
                        break
                    bound[name].pull()
            if failed:
                name = failed[0]
                status = "discarded"
                message = (
                    f"{name}: {bound[name].slave.log[-1] if bound[name].slave.log else 'fmi2DoStep returned discard'}"
                )
                break
            stop_time = t0 + (k + 1) * settings.step if k < whole else settings.stop
            if (k + 1) % every == 0 or k + 1 == n_steps:
                record(recorded, stop_time)
                recorded += 1
            if progress is not None and k % 1000 == 0:
                progress(t)
        guids = {n: bound[n].slave.description.guid for n in order}
        return Result(columns, rows[:recorded].copy(), status, message, stop_time, guids)
    except FmuError as error:
        guids = {n: b.slave.description.guid for n, b in bound.items()}
        return Result(columns, rows[:recorded].copy(), "error", str(error), error.time, guids)
    finally:
        for slave in slaves:
            try:
                slave.terminate()
            except FmuError:
                pass
            slave.free()


def communication_steps(settings: Settings) -> tuple[int, float]:
    """How many whole steps fit from start to stop, and the length of a last, shorter step that
    reaches stop exactly (0 when the span is a whole number of steps, to 1e-9 relative)."""
    span = settings.stop - settings.start
    whole = round(span / settings.step)
    if abs(whole * settings.step - span) <= 1e-9 * span:
        return whole, 0.0
    whole = math.floor(span / settings.step)
    return whole, span - whole * settings.step


def _feeds(order, bound, links, sources, overrides):
    """Per component, a function of t that fills its input array from outputs, sources and overrides."""
    feeds = {}
    for name in order:
        plan = []
        for i, var in enumerate(bound[name].inputs):
            port = Port(name, var)
            if port in overrides:
                plan.append((i, None, 0, lambda _t, value=overrides[port]: value))
            elif port in links:
                src = links[port]
                plan.append(
                    (i, bound[src.component].out_values, bound[src.component].outputs.index(src.variable), None)
                )
            else:
                plan.append((i, None, 0, sources[port]))
        values = bound[name].in_values

        def feed(t, plan=plan, values=values):
            for i, array, j, fn in plan:
                values[i] = array[j] if fn is None else fn(t)

        feeds[name] = feed
    return feeds


def _recorder(order, bound, sources, overrides, rows):
    arrays = [bound[n].out_values for n in order]

    def record(row, t):
        values = [t]
        for array in arrays:
            values.extend(array)
        values.extend(overrides[port] if port in overrides else fn(t) for port, fn in sources.items())
        rows[row] = values

    return record


def _initialize(system: System, bound, links, sources, t0: float) -> None:
    """In initialization mode: set each input and read each output in dependency order."""
    for port in system.port_order():
        b = bound[port.component]
        if port.variable in b.outputs:
            value = b.slave.get_one(port.variable)
            b.out_values[b.outputs.index(port.variable)] = value
        elif port in links:
            src = links[port]
            value = bound[src.component].out_values[bound[src.component].outputs.index(src.variable)]
            b.slave.set({port.variable: value})
            b.in_values[b.inputs.index(port.variable)] = value
        elif port in sources:
            value = sources[port](t0)
            b.slave.set({port.variable: value})
