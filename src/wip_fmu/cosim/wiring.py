"""A system bound for one run: each component's slave on the per-step path, where each driven
input's value comes from (a connection, a source, an event's override), the exchange in the
dependency order of the ports, and the FMI calling sequence up to the first step and after the last."""

from __future__ import annotations

import random
from collections.abc import Callable
from pathlib import Path

from .exchange import BoundSlave, Exchange, Source, exchange_order, plan_sources, port_runs
from .plan import Call
from .slave import FmuError, Slave, open_slave
from .system import Port, System
from .timing import DelayLine, Samples, TimedStep, Timing, current, quantized
from .values import Value

#: opens one component's FMU as a slave: (FMU file, instance name) -> slave (a test passes a fake)
Opener = Callable[[Path, str], Slave]


class Wiring:
    """``system``'s components in ``order``, bound by :meth:`open` (through ``opener``) and
    freed by :meth:`close`, whatever happened in between; ``timing`` acts on its connections."""

    def __init__(
        self,
        system: System,
        order: list[str],
        sources: dict[Port, Source],
        opener: Opener = open_slave,
        timing: Timing | None = None,
        points: tuple[float, float] = (0.0, 1.0),
    ) -> None:
        """``points``: the run's start and step [s], by which a delay line counts (with ``timing``)."""
        self.system, self.order, self.sources, self.opener = system, order, sources, opener
        self.timing = timing or Timing()
        self._start, self._step = points
        self.fed: dict[Port, Source] = {}  # the links the timing transforms: quantized, delayed
        self.delays: list[DelayLine] = []
        self.samples: list[Samples] = []  # the jittered measurements, per channel of the plant
        self.offsets = random.Random(self.timing.seed)  # the jitter's sampling offsets, drawn in order
        self.links = {c.target: c.source for c in system.connections}
        self.overrides: dict[Port, Value] = {}
        self.bound: dict[str, BoundSlave] = {}
        self.chain: list[BoundSlave] = []
        self.exchange = Exchange([])
        #: component -> its period in base steps, where it is not 1 (the master's settings.rates)
        self.periods: dict[str, int] = {}
        self._opened: list[Slave] = []

    def open(self) -> None:
        """Instantiate every component and bind it: its ports in exchange order, its arrays."""
        system = self.system
        fed = self.links.keys() | self.sources.keys()
        driven = {n: {v for v in system.interfaces[n].inputs if Port(n, v) in fed} for n in self.order}
        runs = port_runs(exchange_order(system, driven, set(self.links.values())), system)
        by_name = {c.name: c for c in system.components}
        for name in self.order:
            slave = self.opener(by_name[name].fmu, name)
            self._opened.append(slave)
            interface = system.interfaces[name]
            moved = {
                action: [v for c, a, _, names in runs if c == name and a == action for v in names]
                for action in ("set", "get")
            }
            kinds = {v: interface.variables[v].kind for v in [*interface.inputs, *interface.outputs]}
            self.bound[name] = BoundSlave(slave, moved["set"], interface.outputs, moved["get"], kinds)
        for name, action, kind, variables in runs:
            b = self.bound[name]
            channel = b.channels[kind]
            start = (channel.inputs if action == "set" else channel.outputs).index(variables[0])
            self.exchange.runs.append((b, channel, action, start, len(variables)))
        self.chain = [self.bound[name] for name in self.order]
        self._bind_timing()
        self.replan()

    def _bind_timing(self) -> None:
        """The functions that feed the inputs the timing acts on: a delay line of a controller
        output, or a measured output (its sample when jittered), quantized (:mod:`.timing`)."""
        timing = self.timing
        samples: dict[int, Samples] = {}  # by the id of the plant's channel
        for target, source in self.links.items():
            channel, j = self.bound[source.component].channel(source.variable)
            if target in timing.delayed and timing.delay > 0.0:
                start = self.system.start_value(target)
                initial = 0.0 if start is None else float(start)
                line = DelayLine(channel.out_values, j, initial, self._start, self._step, timing.delay)
                self.delays.append(line)
                self.fed[target] = line
                continue
            read = None
            if timing.jittered and source in timing.measured and channel.kind.name != "String":
                if id(channel) not in samples:
                    samples[id(channel)] = Samples(channel, self._start)
                read = samples[id(channel)].reader(j)
            if source in timing.quantization:
                read = quantized(read or current(channel.out_values, j), timing.quantization[source])
            if read is not None:
                self.fed[target] = read
        self.samples = list(samples.values())

    def replan(self) -> None:
        """Bind each driven input to its value's origin as the overrides are now."""
        plan_sources(self.bound, self.links, self.sources, self.overrides, self.fed)
        self.exchange.plan()

    def split(self, calls: list[Call]) -> list[Call]:
        """``calls`` with the step of the plant in a :class:`TimedStep` where the timing acts within
        it: a delay of a fraction of a step, a jitter (:mod:`.timing`)."""
        timing = self.timing
        _, fraction = timing.steps(self._step)
        fraction = fraction if self.delays else 0.0
        cut = {p.component for p in timing.delayed} if fraction else set()
        cut |= {p.component for p in timing.measured} if self.samples else set()
        out: list[Call] = []
        for call in calls:
            name = call.bound.slave.name
            if call.action != "step" or name not in cut:
                out.append(call)
                continue
            delayed = [call.bound.channel(p.variable) for p in sorted(timing.delayed, key=str) if p.component == name]
            samples = [s for s in self.samples if any(s.channel is c for c in call.bound.channels.values())]
            timed = TimedStep(call.bound, fraction, delayed if fraction else [], samples, timing.jitter, self.offsets)
            out.append(Call("step", call.bound, timed=timed))
        return out

    def record(self, point: int) -> None:
        """The delayed outputs' values at communication point ``point``, kept for later."""
        for line in self.delays:
            line.record(point)

    def drives(self, port: Port) -> bool:
        """Whether a connection or a source drives input ``port``."""
        return port in self.links or port in self.sources

    def override(self, port: Port, value: Value | None) -> None:
        """Hold driven input ``port`` at ``value`` from now on (None: give it back to its driver)."""
        if value is None:
            self.overrides.pop(port, None)
        else:
            self.overrides[port] = value
        self.replan()

    def initialize(self, start: float, stop: float) -> None:
        """Start values, setupExperiment, initialization mode with the exchange at ``start`` [s] in
        dependency order, and every output read on leaving it."""
        by_name = {c.name: c for c in self.system.components}
        for name in self.order:
            slave = self.bound[name].slave
            if by_name[name].start_values:
                slave.set(by_name[name].start_values)
            slave.setup(start, stop)
            slave.enter_initialization()
        self.exchange(start)
        for b in self.chain:
            b.slave.exit_initialization()
            b.pull(start)
        self.record(0)

    def guids(self) -> dict[str, str]:
        """The GUID (FMI 3.0: instantiation token) of each component bound so far."""
        return {n: b.slave.description.guid for n, b in self.bound.items()}

    def close(self) -> None:
        """Terminate and free every slave opened (a failed terminate still frees)."""
        for slave in self._opened:
            try:
                slave.terminate()
            except FmuError:
                pass
            slave.free()
        self._opened.clear()
