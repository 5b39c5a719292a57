"""A test double for the master: slaves whose FMI functions are Python, each call written to a
shared log, for models given as plain Python (no FMU, no ctypes library).

A :class:`FakeModel` has named Real inputs, outputs and parameters, a ``step(values, t, h)`` that
updates its state, and ``outputs(values)`` computed on every get from the inputs as they are then
(direct feedthrough is what the model's function reads)."""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace

from wip_fmu.cosim.slave import FmuError
from wip_fmu.cosim.system import Component, Connection, Interface, System, VariableInfo


@dataclass
class FakeModel:
    inputs: dict[str, float]  # name -> start value
    outputs: list[str]
    #: each output -> the inputs it depends on (the model description's dependencies)
    feedthrough: dict[str, list[str]]
    compute: Callable[[dict[str, float]], dict[str, float]]  # values -> outputs
    advance: Callable[[dict[str, float], float, float], None]  # values, t, h: the state's step
    parameters: dict[str, float] = field(default_factory=dict)
    state: dict[str, float] = field(default_factory=dict)
    #: status of the step from each time, e.g. {0.5: 2}: discard from t = 0.5 s on
    step_status: Callable[[float], int] = lambda _t: 0
    #: status of every set call from t on (3: error)
    set_status: Callable[[float], int] = lambda _t: 0

    def interface(self, name: str) -> Interface:
        variables = {v: VariableInfo("input", "continuous", "Real", repr(s)) for v, s in self.inputs.items()}
        variables |= {v: VariableInfo("output", "continuous", "Real") for v in self.outputs}
        variables |= {v: VariableInfo("parameter", "tunable", "Real", repr(s)) for v, s in self.parameters.items()}
        return Interface(name, list(self.inputs), list(self.outputs), dict(self.feedthrough), variables)


#: fmi2SetReal's and fmi2GetReal's C type, and fmi2DoStep's
VALUES = ctypes.CFUNCTYPE(
    ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t, ctypes.POINTER(ctypes.c_double)
)
DO_STEP = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)


class FakeSlave:
    """One instance of a :class:`FakeModel`, as the master sees a slave."""

    fmi = 2

    def __init__(self, name: str, model: FakeModel, calls: list[tuple]) -> None:
        self.name, self.model, self.calls = name, model, calls
        self.names = [*model.inputs, *model.outputs, *model.parameters]
        self.values: dict[str, float] = {**model.inputs, **model.parameters, **model.state}
        self.time = 0.0
        self.log: list[str] = []
        self.fmu = SimpleNamespace(component=ctypes.c_void_p(id(self)))
        self.description = SimpleNamespace(guid=f"{{fake-{name}}}")
        # C function pointers, as an FMU's own are: the compiled executor calls them too
        self.functions = {
            "fmi2SetReal": VALUES(self._set_real),
            "fmi2GetReal": VALUES(self._get_real),
            "fmi2DoStep": DO_STEP(self._do_step),
        }

    # the per-step path: raw FMI functions with the C signatures
    def raw(self, name: str) -> Callable[..., int]:
        return self.functions[name]

    def values_arguments(self, refs: ctypes.Array, n: int, values: ctypes.Array) -> tuple:
        return (self.fmu.component, refs, n, values)

    def value_references(self, names: list[str]) -> ctypes.Array:
        return (ctypes.c_uint * len(names))(*[self.names.index(n) for n in names])

    def failure(self, call: str, status: int, time: float) -> FmuError:
        return FmuError(self.name, call, time, status, self.log)

    def _set_real(self, _c: object, refs: ctypes.Array, n: int, values: ctypes.Array) -> int:
        named = {self.names[refs[i]]: values[i] for i in range(n)}
        self.calls.append((self.name, "set", named))
        status = self.model.set_status(self.time)
        if status < 2:
            self.values.update(named)
        else:
            self.log.append(f"set refused at t = {self.time}")
        return status

    def _get_real(self, _c: object, refs: ctypes.Array, n: int, values: ctypes.Array) -> int:
        outputs = self.model.compute(self.values)
        names = [self.names[refs[i]] for i in range(n)]
        for i, name in enumerate(names):
            values[i] = outputs[name]
        self.calls.append((self.name, "get", {name: outputs[name] for name in names}))
        return 0

    def _do_step(self, _c: object, t: float, h: float, _flag: int) -> int:
        self.calls.append((self.name, "doStep", t, h))
        status = self.model.step_status(t)
        if status == 2:
            self.log.append(f"step from t = {t} discarded")
            return 2
        self.model.advance(self.values, t, h)
        self.time = t + h
        return status

    # the calls around the steps
    def set(self, values: dict[str, float]) -> None:
        self.calls.append((self.name, "set by name", dict(values)))
        self.values.update(values)

    def setup(self, start: float, stop: float) -> None:
        self.time = start
        self.calls.append((self.name, "setup", start, stop))

    def enter_initialization(self) -> None:
        self.calls.append((self.name, "enter initialization"))

    def exit_initialization(self) -> None:
        self.calls.append((self.name, "exit initialization"))

    def terminate(self) -> None:
        self.calls.append((self.name, "terminate"))

    def free(self) -> None:
        self.calls.append((self.name, "free"))


class FakeSystem:
    """Fake models by component name, connected: ``system`` for the master, ``opener`` for it to
    instantiate them, ``calls`` the log of every call made."""

    def __init__(self, models: dict[str, FakeModel], connections: list[str]) -> None:
        self.models = models
        self.calls: list[tuple] = []
        self.slaves: dict[str, FakeSlave] = {}
        components = [Component(name, Path(f"{name}.fmu")) for name in models]
        known = {name: model.interface(name) for name, model in models.items()}
        self.system = System(components, [Connection.parse(c) for c in connections], known)

    def opener(self, _fmu: Path, name: str) -> FakeSlave:
        self.calls.append((name, "instantiate"))
        self.slaves[name] = FakeSlave(name, self.models[name], self.calls)
        return self.slaves[name]

    def of(self, *kinds: str) -> list[tuple]:
        """The calls of these kinds, in order."""
        return [call for call in self.calls if call[1] in kinds]
