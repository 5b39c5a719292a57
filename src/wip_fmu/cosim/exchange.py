"""The master's per-step path: each slave bound once to ctypes arrays (one set per kind of port)
and its FMU's own functions, and the exchange of the values at one communication point in the
dependency order of the ports."""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from typing import Any

from .slave import Slave, StepFlagsError
from .system import Port, System
from .values import Kind, c_value, from_c

#: An external input: a function of time [s] -> value, set before each step (e.g. a disturbance).
Source = Callable[[float], float]
#: the class of every C function ctypes calls (an FMU's own, a CFUNCTYPE callback)
C_FUNCTION = ctypes.CFUNCTYPE(ctypes.c_int).__bases__[0]
#: a C function without argument types: called with ctypes objects, it converts nothing
_LEAN = ctypes.CDLL(None)._FuncPtr


def lean_call(slave: Slave, function: Callable[..., int], refs: ctypes.Array, n: int, values: ctypes.Array) -> tuple:
    """``(function, arguments)`` for a set or get of ``n`` values that the Python executor calls at
    every step: the FMU's function without argument types and its arguments made ctypes objects
    once, so that a call converts nothing (0.26 against 0.66 us a call through fmpy's argtypes,
    issue 26's measurement). A function that is no C function is left as it is."""
    arguments = slave.values_arguments(refs, n, values)
    if not isinstance(function, C_FUNCTION):
        return function, arguments
    lean = _LEAN(ctypes.cast(function, ctypes.c_void_p).value or 0)  # type: ignore[arg-type]
    lean.restype = ctypes.c_int
    component = arguments[0] if isinstance(arguments[0], ctypes.c_void_p) else ctypes.c_void_p(arguments[0])
    counts = (ctypes.c_size_t(n),) * (len(arguments) - 3)  # FMI 3.0 passes nValues too
    return lean, (component, refs, counts[0], values, *counts[1:])


class Channel:
    """The ports of one kind (Real, Integer with Enumeration, Boolean, String) of one slave on the
    per-step path: value references and C arrays prepared once, the FMU's own fmi2Set/Get function
    of the kind called through ctypes. ``outputs`` has the connected ones first: between recorded
    points only those are read. ``links`` and ``functions`` say where each input's value comes
    from (:func:`plan_sources`)."""

    def __init__(self, slave: Slave, kind: Kind, inputs: list[str], outputs: list[str], connected: list[str]) -> None:
        self.kind = kind
        self.inputs = inputs
        self.outputs = connected + [o for o in outputs if o not in connected]
        self.n_in, self.n_out, self.n_connected = len(inputs), len(outputs), len(connected)
        self.in_refs = slave.value_references(inputs)
        self.out_refs = slave.value_references(self.outputs)
        self.in_values = (kind.ctype * len(inputs))()
        self.out_values = (kind.ctype * len(outputs))()
        self.links: list[tuple[int, ctypes.Array[Any], int]] = []  # input <- (output array, index)
        self.functions: list[tuple[int, Source]] = []  # input <- a function of time
        self.set, self.get = slave.raw(kind.setter), slave.raw(kind.getter)
        # the per-step calls' arguments, made once: function(*arguments)
        arguments = slave.values_arguments
        self.set_all = arguments(self.in_refs, self.n_in, self.in_values)
        self.get_all = arguments(self.out_refs, self.n_out, self.out_values)
        self.get_connected = arguments(self.out_refs, self.n_connected, self.out_values)

    def value(self, output: str) -> float | int | str:
        return from_c(self.out_values[self.outputs.index(output)])


class BoundSlave:
    """One slave on the per-step path: a :class:`Channel` per kind of its ports, and its FMU's own
    fmi2DoStep, called through ctypes without a wrapper per call.

    ``inputs``, ``outputs`` and ``connected`` come in exchange order (see :func:`port_runs`);
    ``kinds`` gives each variable's kind. The paper's loop is all Real: one channel each.
    """

    def __init__(
        self, slave: Slave, inputs: list[str], outputs: list[str], connected: list[str], kinds: dict[str, Kind]
    ) -> None:
        self.slave = slave
        self.outputs = outputs  # the FMU's order, for the results
        self.channels: dict[str, Channel] = {}
        for name in dict.fromkeys(kinds[v].name for v in [*inputs, *outputs]):
            of = lambda names, name=name: [v for v in names if kinds[v].name == name]  # noqa: E731
            kind = next(kinds[v] for v in [*inputs, *outputs] if kinds[v].name == name)
            self.channels[name] = Channel(slave, kind, of(inputs), of(outputs), of(connected))
        self.component = slave.fmu.component
        #: an FMI 3.0 step asked to terminate the simulation (its terminateSimulation)
        self.terminate_asked = False
        # the FMU's own fmiXDoStep (the compiled loop calls it too)
        if slave.fmi == 3:
            self.do_step = slave.raw("fmi3DoStep")
            # eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime: outputs
            self._flags = (ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double())
            self._step_out = tuple(ctypes.byref(flag) for flag in self._flags)
            self.step: Callable[[float, float], bool] = self._step3
        else:
            self.do_step = slave.raw("fmi2DoStep")
            self.step = self._step2
        self.prepare()

    def prepare(self) -> None:
        """The per-step calls of :meth:`push` and :meth:`pull`, from the channels' functions as they are now."""
        with_inputs = [c for c in self.channels.values() if c.n_in]
        self._sets = [(c.set, c.set_all, c.in_values, c.links, c.functions, c.kind.setter) for c in with_inputs]
        self._reads = [c for c in self.channels.values() if c.n_out]

    def channel(self, variable: str) -> tuple[Channel, int]:
        """The channel of an input or output, and its index there."""
        for channel in self.channels.values():
            for names in (channel.inputs, channel.outputs):
                if variable in names:
                    return channel, names.index(variable)
        raise KeyError(variable)

    def push(self, t: float) -> None:
        """Fill all the inputs from their sources and set them."""
        for function, arguments, values, links, functions, name in self._sets:
            for i, array, j in links:
                values[i] = array[j]
            for i, fn in functions:
                values[i] = fn(t)
            status = function(*arguments)
            if status > 1:
                raise self.slave.failure(name, status, t)

    def _step2(self, t: float, h: float) -> bool:
        """doStep: True when done, False on discard."""
        status = self.do_step(self.component, t, h, 1)
        if status < 2:
            return True
        if status == 2:
            return False
        raise self.slave.failure("fmi2DoStep", status, t)

    def _step3(self, t: float, h: float) -> bool:
        """fmi3DoStep, noSetFMUStatePriorToCurrentPoint true: True when done (``terminate_asked``
        set when the FMU asks to end the run), False on discard; a flag the master did not allow
        (earlyReturn, eventHandlingNeeded) is a :class:`~.slave.StepFlagsError`."""
        status = self.do_step(self.component, t, h, True, *self._step_out)
        if status < 2:
            event, terminate, early, _ = self._flags
            if early.value or event.value:
                raise StepFlagsError(self.slave.name, t, 1 if early.value else 2)
            if terminate.value:
                self.terminate_asked = True
            return True
        if status == 2:
            return False
        raise self.slave.failure("fmi3DoStep", status, t)

    def pull(self, t: float, every_output: bool = True) -> None:
        """Read the outputs (only the connected ones unless ``every_output``)."""
        for c in self._reads:
            if every_output or c.n_connected:
                status = c.get(*(c.get_all if every_output else c.get_connected))
                if status > 1:
                    raise self.slave.failure(c.kind.getter, status, t)

    def values(self) -> dict[str, float | int | str]:
        """Every output's last value read, by name."""
        return {o: self.channel(o)[0].value(o) for o in self.outputs}


def view(array: ctypes.Array, start: int, n: int) -> ctypes.Array:
    """``array[start:start + n]`` as a ctypes array sharing its memory."""
    return (array._type_ * n).from_buffer(array, start * ctypes.sizeof(array._type_))


class Exchange:
    """The values at one communication point, moved in the dependency order of the ports: one
    fmi2Set or fmi2Get call per run of consecutive ports of one slave and one kind."""

    def __init__(self, runs: list[tuple[BoundSlave, Channel, str, int, int]]) -> None:
        self.runs = runs
        self.calls: list[tuple] = []

    def plan(self) -> None:
        """Bind each run to its channel's arrays and sources (again after :func:`plan_sources`)."""
        self.calls = []
        for b, c, action, start, n in self.runs:
            if action == "get":
                refs, values = view(c.out_refs, start, n), view(c.out_values, start, n)
                arguments = b.slave.values_arguments(refs, n, values)
                self.calls.append((c.get, arguments, values, (), (), b, c.kind.getter))
            else:
                links = [(i - start, array, j) for i, array, j in c.links if start <= i < start + n]
                functions = [(i - start, fn) for i, fn in c.functions if start <= i < start + n]
                refs, values = view(c.in_refs, start, n), view(c.in_values, start, n)
                arguments = b.slave.values_arguments(refs, n, values)
                self.calls.append((c.set, arguments, values, links, functions, b, c.kind.setter))

    def __call__(self, t: float) -> None:
        for function, arguments, values, links, functions, b, name in self.calls:
            for i, array, j in links:
                values[i] = array[j]
            for i, fn in functions:
                values[i] = fn(t)
            status = function(*arguments)
            if status > 1:
                raise b.slave.failure(name, status, t)


def exchange_order(system: System, driven: dict[str, set[str]], connected: set[Port]) -> list[Port]:
    """The ports an exchange moves (driven inputs, connected outputs), in dependency order."""
    return [port for port in system.port_order() if port.variable in driven[port.component] or port in connected]


def port_runs(order: list[Port], system: System) -> list[tuple[str, str, str, list[str]]]:
    """Consecutive ports of one component, one action and one kind, merged: (component, get/set,
    kind, variables)."""
    runs: list[tuple[str, str, str, list[str]]] = []
    for port in order:
        info = system.info(port)
        action = "get" if info.causality == "output" else "set"
        key = (port.component, action, info.kind.name)
        if runs and runs[-1][:3] == key:
            runs[-1][3].append(port.variable)
        else:
            runs.append((*key, [port.variable]))
    return runs


def plan_sources(
    bound: dict[str, BoundSlave],
    links: dict[Port, Port],
    sources: dict[Port, Source],
    overrides,  # noqa: ANN001 - Port -> Value
    fed: dict[Port, Source] | None = None,
) -> None:
    """Where each driven input's value comes from: an override, ``fed`` (a link the timing
    transforms: quantized, delayed; :mod:`.timing`), a connected output, or a source."""
    for name, b in bound.items():
        for channel in b.channels.values():
            channel.links[:], channel.functions[:] = [], []
            for i, var in enumerate(channel.inputs):
                port = Port(name, var)
                if port in overrides:
                    channel.functions.append((i, constant(c_value(overrides[port]))))
                elif fed and port in fed:
                    channel.functions.append((i, fed[port]))
                elif port in links:
                    source, j = bound[links[port].component].channel(links[port].variable)
                    channel.links.append((i, source.out_values, j))
                else:
                    channel.functions.append((i, sources[port]))


def constant(value: Any) -> Source:
    """A source that gives ``value``, a C value of the input's kind, at every time (an override)."""
    return lambda _t: value
