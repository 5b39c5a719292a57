"""The master's per-step path: each slave bound once to ctypes arrays and its FMU's own functions,
and the exchange of the values at one communication point in the dependency order of the ports."""

from __future__ import annotations

import ctypes
from collections.abc import Callable

from fmpy.fmi2 import fmi2Real

from .slave import Slave
from .system import Port, System

#: An external input: a function of time [s] -> value, set before each step (e.g. a disturbance).
Source = Callable[[float], float]


class BoundSlave:
    """One slave on the per-step path: value references and arrays prepared once, and the FMU's
    own fmi2SetReal, fmi2DoStep and fmi2GetReal called through ctypes, without a wrapper per call.

    ``inputs`` and ``outputs`` come in exchange order (see :func:`_exchange_plan`), the connected
    outputs first: between recorded points only those are read. ``links`` and ``functions``
    say where each input's value comes from (:func:`plan_sources`).
    """

    def __init__(self, slave: Slave, inputs: list[str], outputs: list[str], connected: list[str]) -> None:
        self.slave = slave
        self.inputs = inputs
        self.outputs = connected + [o for o in outputs if o not in connected]
        self.declared = [self.outputs.index(o) for o in outputs]  # the FMU's order, for the results
        self.n_in, self.n_out, self.n_connected = len(inputs), len(outputs), len(connected)
        self.in_refs = slave.value_references(inputs)
        self.out_refs = slave.value_references(self.outputs)
        self.in_values = (fmi2Real * len(inputs))()
        self.out_values = (fmi2Real * len(outputs))()
        self.links: list[tuple[int, object, int]] = []  # input <- (output array, index)
        self.functions: list[tuple[int, Source]] = []  # input <- a function of time
        rest = len(outputs) - len(connected)
        self._rest = (view(self.out_refs, len(connected), rest), view(self.out_values, len(connected), rest), rest)
        fmu = slave.fmu
        self.component = fmu.component
        self._set_real = slave.raw("fmi2SetReal")
        self._do_step = slave.raw("fmi2DoStep")
        self._get_real = slave.raw("fmi2GetReal")

    def push(self, t: float) -> None:
        """Fill all the inputs from their sources and set them."""
        values = self.in_values
        for i, array, j in self.links:
            values[i] = array[j]
        for i, fn in self.functions:
            values[i] = fn(t)
        if self.n_in:
            status = self._set_real(self.component, self.in_refs, self.n_in, values)
            if status > 1:
                raise self.slave.failure("fmi2SetReal", status, t)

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

    def pull_rest(self, t: float) -> None:
        """Read the outputs that nothing is connected to."""
        refs, values, n = self._rest
        if n:
            status = self._get_real(self.component, refs, n, values)
            if status > 1:
                raise self.slave.failure("fmi2GetReal", status, t)


def view(array: ctypes.Array, start: int, n: int) -> ctypes.Array:
    """``array[start:start + n]`` as a ctypes array sharing its memory."""
    return (array._type_ * n).from_buffer(array, start * ctypes.sizeof(array._type_))


class Exchange:
    """The values at one communication point, moved in the dependency order of the ports: one
    fmi2SetReal or fmi2GetReal per run of consecutive ports of one slave."""

    def __init__(self, runs: list[tuple[BoundSlave, str, int, int]]) -> None:
        self.runs = runs
        self.calls: list[tuple] = []

    def plan(self) -> None:
        """Bind each run to its slave's arrays and sources (again after :func:`plan_sources`)."""
        self.calls = []
        for b, kind, start, n in self.runs:
            if kind == "get":
                refs, values = view(b.out_refs, start, n), view(b.out_values, start, n)
                self.calls.append((b._get_real, b.component, refs, n, values, (), (), b, "fmi2GetReal"))
            else:
                links = [(i - start, array, j) for i, array, j in b.links if start <= i < start + n]
                functions = [(i - start, fn) for i, fn in b.functions if start <= i < start + n]
                refs, values = view(b.in_refs, start, n), view(b.in_values, start, n)
                self.calls.append((b._set_real, b.component, refs, n, values, links, functions, b, "fmi2SetReal"))

    def __call__(self, t: float) -> None:
        for function, component, refs, n, values, links, functions, b, name in self.calls:
            for i, array, j in links:
                values[i] = array[j]
            for i, fn in functions:
                values[i] = fn(t)
            status = function(component, refs, n, values)
            if status > 1:
                raise b.slave.failure(name, status, t)


def exchange_order(system: System, driven: dict[str, set[str]], connected: set[Port]) -> list[Port]:
    """The ports an exchange moves (driven inputs, connected outputs), in dependency order."""
    return [port for port in system.port_order() if port.variable in driven[port.component] or port in connected]


def port_runs(order: list[Port], outputs: dict[str, list[str]]) -> list[tuple[str, str, list[str]]]:
    """Consecutive ports of one component and one kind, merged: (component, get/set, variables)."""
    runs: list[tuple[str, str, list[str]]] = []
    for port in order:
        kind = "get" if port.variable in outputs[port.component] else "set"
        if runs and runs[-1][0] == port.component and runs[-1][1] == kind:
            runs[-1][2].append(port.variable)
        else:
            runs.append((port.component, kind, [port.variable]))
    return runs


def plan_sources(bound: dict[str, BoundSlave], links: dict[Port, Port], sources: dict[Port, Source], overrides) -> None:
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
