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
    """One slave on the per-step path: value references and arrays prepared once, and the FMU's
    own fmi2SetReal, fmi2DoStep and fmi2GetReal called through ctypes, without a wrapper per call.

    The connected outputs come first in ``outputs``: between recorded points only those are read.
    """

    def __init__(self, slave: Slave, inputs: list[str], outputs: list[str], connected: set[str]) -> None:
        self.slave = slave
        self.inputs = inputs
        self.outputs = [o for o in outputs if o in connected] + [o for o in outputs if o not in connected]
        self.declared = [self.outputs.index(o) for o in outputs]  # the FMU's order, for the results
        self.n_in, self.n_out, self.n_connected = len(inputs), len(outputs), len(connected)
        self.in_refs = slave.value_references(inputs)
        self.out_refs = slave.value_references(self.outputs)
        self.in_values = (fmi2Real * len(inputs))()
        self.out_values = (fmi2Real * len(outputs))()
        self.links: list[tuple[int, object, int]] = []  # input <- (output array, index)
        self.functions: list[tuple[int, Source]] = []  # input <- a function of time
        fmu = slave.fmu
        self.component = fmu.component
        self._set_real = fmu._functions["fmi2SetReal"]
        self._do_step = fmu._functions["fmi2DoStep"]
        self._get_real = fmu._functions["fmi2GetReal"]

    def push(self, t: float) -> None:
        """Fill the inputs from their sources and set them."""
        values = self.in_values
        for i, array, j in self.links:
            values[i] = array[j]
        for i, fn in self.functions:
            values[i] = fn(t)
        if self.n_in:
            status = self._set_real(self.component, self.in_refs, self.n_in, values)
            if status > 1:
                raise self.slave.failure("fmi2SetReal", status, t)

    def advance(self, t: float, h: float, every_output: bool) -> bool:
        """One Gauss-Seidel turn: :meth:`push`, :meth:`step`, :meth:`pull` in one call; False on discard."""
        self.push(t)
        status = self._do_step(self.component, t, h, 1)
        if status > 1:
            if status == 2:
                return False
            raise self.slave.failure("fmi2DoStep", status, t)
        n = self.n_out if every_output else self.n_connected
        if n:
            status = self._get_real(self.component, self.out_refs, n, self.out_values)
            if status > 1:
                raise self.slave.failure("fmi2GetReal", status, t)
        return True

    def step(self, t: float, h: float) -> bool:
        """doStep: True when done, False on discard."""
        status = self._do_step(self.component, t, h, 1)
        if status < 2:
            return True
        if status == 2:
            return False
        raise self.slave.failure("fmi2DoStep", status, t)

    def pull(self, t: float, every_output: bool = True) -> None:
        """Read the outputs (only the connected ones unless ``every_output``)."""
        n = self.n_out if every_output else self.n_connected
        if n:
            status = self._get_real(self.component, self.out_refs, n, self.out_values)
            if status > 1:
                raise self.slave.failure("fmi2GetReal", status, t)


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
            connected = {p.variable for p in links.values() if p.component == name}
            bound[name] = _Bound(slave, driven, interface.outputs, connected)
        columns = ["time"] + [f"{n}.{o}" for n in order for o in system.interfaces[n].outputs]
        columns += [str(p) for p in sources]
        overrides: dict[Port, float] = {}
        _plan(bound, links, sources, overrides)
        chain = [bound[name] for name in order]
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
            bound[name].pull(t0)
        record(0, t0)
        recorded = 1

        status, message, next_event, stop_time = "completed", "", 0, t0
        jacobi = settings.algorithm == "jacobi"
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
                    _plan(bound, links, sources, overrides)
                else:
                    value = event.value
                    if value is None:  # an input nothing drives, released: back to its start value
                        value = by_name[event.port.component].start_values.get(event.port.variable)
                        if value is None:
                            value = system.interfaces[event.port.component].variables[event.port.variable].start_value()
                    bound[event.port.component].slave.set({event.port.variable: value})
            full = (k + 1) % every == 0 or k + 1 == n_steps
            failed = None
            if jacobi:
                for b in chain:
                    b.push(t)
                stepped = [b.step(t, h) for b in chain]
                failed = next((b for b, ok in zip(chain, stepped) if not ok), None)
                for b in chain:
                    b.pull(t, full)
            else:
                for b in chain:
                    if not b.advance(t, h, full):
                        failed = b
                        break
            if failed is not None:
                status = "discarded"
                log = failed.slave.log
                message = f"{failed.slave.name}: {log[-1] if log else 'fmi2DoStep returned discard'}"
                break
            stop_time = t0 + (k + 1) * settings.step if k < whole else settings.stop
            if full:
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


def _plan(bound: dict[str, _Bound], links: dict[Port, Port], sources: dict[Port, Source], overrides) -> None:
    """Where each driven input's value comes from: an override, a connected output, or a source."""
    for name, b in bound.items():
        b.links, b.functions = [], []
        for i, var in enumerate(b.inputs):
            port = Port(name, var)
            if port in overrides:
                b.functions.append((i, lambda _t, value=overrides[port]: value))
            elif port in links:
                src = bound[links[port].component]
                b.links.append((i, src.out_values, src.outputs.index(links[port].variable)))
            else:
                b.functions.append((i, sources[port]))


def _recorder(order, bound, sources, overrides, rows):
    arrays = [(bound[n].out_values, bound[n].declared) for n in order]

    def record(row, t):
        values = [t]
        for array, declared in arrays:
            values.extend([array[i] for i in declared])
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
