"""One FMI 2.0 co-simulation slave on fmpy, with named access, captured logs and clear errors."""

from __future__ import annotations

import ctypes
import os
import shutil
import threading
from collections.abc import Iterable, Sequence
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2ValueReference,
)
from fmpy.model_description import ModelDescription

from .system import VariableInfo
from .values import KINDS, Value, c_value, from_c

STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")
_libc = ctypes.CDLL(None)
_libc.calloc.restype = ctypes.c_void_p
_libc.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
_libc.free.argtypes = [ctypes.c_void_p]


# fmpy's logger proxy (which formats the FMU's printf-style messages) keeps one logger for the
# whole process, so one callback serves every slave and hands each message to the instance it names.
_LOGS: dict[str, list[list[str]]] = {}


def _dispatch_log(_env: object, instance: bytes, status: int, _category: bytes, message: bytes) -> None:
    text = message.decode("utf-8", "replace") if message else ""
    for log in _LOGS.get(instance.decode("utf-8", "replace") if instance else "", []):
        log.append(text)


_LOGGER = fmi2CallbackLoggerTYPE(_dispatch_log)
_LOADING = threading.Lock()


class FmuError(Exception):
    """An FMI call that failed: which instance, which call, when, the status and the FMU's log."""

    def __init__(self, instance: str, call: str, time: float, status: int, log: Sequence[str]) -> None:
        self.instance, self.call, self.time, self.status, self.log = instance, call, time, status, list(log)
        label = STATUS[status] if 0 <= status < len(STATUS) else str(status)
        detail = f": {log[-1]}" if log else ""
        super().__init__(f"{instance}: {call} returned {label} at t = {time:.9g} s{detail}")


class UnknownVariableError(KeyError):
    """A variable name that the FMU does not have."""

    def __init__(self, instance: str, name: str) -> None:
        super().__init__(f"{instance}: no variable named '{name}'")
        self.message = f"{instance}: no variable named '{name}'"

    def __str__(self) -> str:
        return self.message


class Slave:
    """An instantiated FMU. Values are set and read by variable name; every FMI call that returns
    error or fatal raises :class:`FmuError`; :meth:`step` returns False on discard."""

    def __init__(self, fmu: str | Path, name: str, logging_on: bool = True) -> None:
        self.path = Path(fmu)
        self.name = name
        self.description: ModelDescription = read_model_description(str(self.path))
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.log: list[str] = []
        self.time = 0.0
        self._unzip_dir = extract(str(self.path))
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = _LOGGER
        _LOGS.setdefault(name, []).append(self.log)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_libc.calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(_libc.free)
        try:
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(ctypes.byref(self._callbacks))
        except Exception:  # noqa: BLE001 - without the proxy, messages arrive unformatted
            pass
        # fmpy changes the process's working directory while it loads the library, and leaves it
        # there if the load fails: FMUs loaded from two threads at once (a sweep on threads) could
        # leave the process in another FMU's removed folder. One load at a time, and the folder put back.
        with _LOADING:
            work_dir = os.getcwd()
            try:
                self.fmu = FMU2Slave(
                    guid=self.description.guid,
                    unzipDirectory=self._unzip_dir,
                    modelIdentifier=self.description.coSimulation.modelIdentifier,
                    instanceName=name,
                )
            finally:
                os.chdir(work_dir)
        try:
            self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging_on)
        except Exception as error:  # noqa: BLE001 - fmpy raises a plain Exception when instantiation fails
            raise FmuError(self.name, "fmi2Instantiate", self.time, 4, [*self.log, str(error)]) from None

    def raw(self, name: str):  # noqa: ANN201 - a ctypes function of the FMU's library
        """The FMU library's own function ``name`` (``fmi2SetReal``, ...), for a per-step path
        without fmpy's checking wrapper. fmpy keeps these in a private table: this is the one
        place that reaches into it (fmpy is bounded in pyproject.toml; a test checks the table)."""
        return self.fmu._functions[name]

    def failure(self, call: str, status: int, time: float) -> FmuError:
        """The error for an FMI call that returned ``status`` at ``time``."""
        return FmuError(self.name, call, time, status, self.log)

    def _call(self, call: str, action):  # noqa: ANN001, ANN202
        try:
            return action()
        except FMICallException as error:
            raise FmuError(self.name, call, self.time, error.status, self.log) from None

    # --- variables ----------------------------------------------------------------------------

    def variable(self, name: str):  # noqa: ANN201 - fmpy's ScalarVariable
        try:
            return self.variables[name]
        except KeyError:
            raise UnknownVariableError(self.name, name) from None

    def value_references(self, names: Iterable[str]) -> ctypes.Array:
        refs = [self.variable(n).valueReference for n in names]
        return (fmi2ValueReference * len(refs))(*refs)

    def set(self, values: dict[str, Value]) -> None:
        """Set variables of any type by name, each value checked for its variable's type
        (:func:`values.convert`: ValueError with the reason); one fmi2Set call per kind."""
        groups: dict[str, list[tuple[int, object]]] = {}
        for name, value in values.items():
            variable = self.variable(name)
            info = VariableInfo.of(variable)
            try:
                converted = info.convert(value)
            except ValueError as error:
                raise ValueError(f"{self.name}.{name} {error}") from None
            groups.setdefault(info.kind.name, []).append((variable.valueReference, c_value(converted)))
        for name, pairs in groups.items():
            kind = KINDS[name]
            refs = (fmi2ValueReference * len(pairs))(*(ref for ref, _ in pairs))
            data = (kind.ctype * len(pairs))(*(value for _, value in pairs))
            status = self.raw(kind.setter)(self.fmu.component, refs, len(pairs), data)
            if status > 1:
                raise self.failure(kind.setter, status, self.time)

    def get(self, names: Sequence[str]) -> list[Value]:
        """Values of any type by name (a Boolean as True or False, a String as str)."""
        found: list[Value] = [0.0] * len(names)
        groups: dict[str, list[int]] = {}
        for i, name in enumerate(names):
            groups.setdefault(VariableInfo.of(self.variable(name)).kind.name, []).append(i)
        for name, indices in groups.items():
            kind = KINDS[name]
            refs = self.value_references([names[i] for i in indices])
            data = (kind.ctype * len(indices))()
            status = self.raw(kind.getter)(self.fmu.component, refs, len(indices), data)
            if status > 1:
                raise self.failure(kind.getter, status, self.time)
            for i, value in zip(indices, data):
                found[i] = bool(value) if name == "Boolean" else from_c(value)
        return found

    def set_reals(self, refs: ctypes.Array, values: ctypes.Array) -> None:
        """fmi2SetReal with prepared arrays (no allocation)."""
        try:
            self.fmu.fmi2SetReal(self.fmu.component, refs, len(refs), values)
        except FMICallException as error:
            raise FmuError(self.name, "fmi2SetReal", self.time, error.status, self.log) from None

    def get_reals(self, refs: ctypes.Array, values: ctypes.Array) -> None:
        """fmi2GetReal into a prepared array."""
        try:
            self.fmu.fmi2GetReal(self.fmu.component, refs, len(refs), values)
        except FMICallException as error:
            raise FmuError(self.name, "fmi2GetReal", self.time, error.status, self.log) from None

    def get_one(self, name: str) -> Value:
        return self.get([name])[0]

    # --- life cycle -----------------------------------------------------------------------------

    def setup(self, start_time: float = 0.0, stop_time: float | None = None, tolerance: float | None = None) -> None:
        self.time = start_time
        self._call("fmi2SetupExperiment", lambda: self.fmu.setupExperiment(tolerance, start_time, stop_time))

    def enter_initialization(self) -> None:
        self._call("fmi2EnterInitializationMode", self.fmu.enterInitializationMode)

    def exit_initialization(self) -> None:
        self._call("fmi2ExitInitializationMode", self.fmu.exitInitializationMode)

    def initialize(
        self, start_time: float = 0.0, values: dict[str, Value] | None = None, stop_time: float | None = None
    ) -> None:
        """Set start values, set up the experiment and pass through initialization mode."""
        if values:
            self.set(values)
        self.setup(start_time, stop_time)
        self.enter_initialization()
        self.exit_initialization()

    def step(self, t: float, h: float) -> bool:
        """doStep from ``t`` over ``h``: True when done, False on fmi2Discard."""
        self.time = t
        try:
            self.fmu.doStep(t, h)
        except FMICallException as error:
            if error.status == 2:
                return False
            raise FmuError(self.name, "fmi2DoStep", t, error.status, self.log) from None
        self.time = t + h
        return True

    # --- FMU state ------------------------------------------------------------------------------

    def get_state(self) -> object:
        return self._call("fmi2GetFMUstate", self.fmu.getFMUstate)

    def set_state(self, state: object) -> None:
        self._call("fmi2SetFMUstate", lambda: self.fmu.setFMUstate(state))

    def free_state(self, state: object) -> None:
        self._call("fmi2FreeFMUstate", lambda: self.fmu.freeFMUstate(state))

    def serialize_state(self, state: object) -> bytes:
        return self._call("fmi2SerializeFMUstate", lambda: self.fmu.serializeFMUstate(state))

    def deserialize_state(self, data: bytes) -> object:
        return self._call("fmi2DeSerializeFMUstate", lambda: self.fmu.deSerializeFMUstate(data))

    # --- end --------------------------------------------------------------------------------------

    def terminate(self) -> None:
        self._call("fmi2Terminate", self.fmu.terminate)

    def free(self) -> None:
        """Free the instance and remove its extracted files; safe to call twice."""
        if self.fmu is not None:
            try:
                self.fmu.freeInstance()
            finally:
                self.fmu = None
                logs = _LOGS.get(self.name, [])
                if any(log is self.log for log in logs):
                    logs[:] = [log for log in logs if log is not self.log]
                shutil.rmtree(self._unzip_dir, ignore_errors=True)

    def __enter__(self) -> Slave:
        return self

    def __exit__(self, *_: object) -> None:
        self.free()
