"""One FMI 2.0 co-simulation slave on fmpy, with named access, captured logs and clear errors."""

from __future__ import annotations

import ctypes
import os
import threading
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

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

from ..errors import InputError, RunError
from .descriptions import model_description
from .system import VariableInfo
from .unpacked import UnpackError, release, unpack
from .values import Kind, Value, c_value, from_c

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


class FmuError(RunError):
    """An FMI call that failed: which instance, which call, when, the status and the FMU's log."""

    def __init__(
        self, instance: str, call: str, time: float, status: int, log: Sequence[str], what: str | None = None
    ) -> None:
        """``what``: what the call did wrong, where its status does not say it (the message names it)."""
        self.instance, self.call, self.time, self.status, self.log = instance, call, time, status, list(log)
        label = STATUS[status] if 0 <= status < len(STATUS) else str(status)
        detail = f": {log[-1]}" if log else ""
        said = (
            f"{call} from t = {time:.9g} s {what}" if what else f"{call} returned {label} at t = {time:.9g} s{detail}"
        )
        super().__init__(f"{instance}: {said}")


class StepFlagsError(FmuError):
    """An fmi3DoStep that answered OK with a flag this master did not allow (it instantiates with
    eventModeUsed and earlyReturnAllowed false, so an FMU may set neither)."""

    FLAGS = {1: "returned early (earlyReturn)", 2: "asked for event handling (eventHandlingNeeded)"}

    def __init__(self, instance: str, time: float, flag: int) -> None:
        allowed = "which this master does not allow (it instantiates without early return and event mode)"
        what = f"{self.FLAGS[flag]}, {allowed}"
        super().__init__(instance, "fmi3DoStep", time, 3, [], what)


class UnknownVariableError(InputError, KeyError):
    """A variable name that the FMU does not have."""

    def __init__(self, instance: str, name: str) -> None:
        super().__init__(f"{instance}: no variable named '{name}'")
        self.message = f"{instance}: no variable named '{name}'"

    def __str__(self) -> str:
        return self.message


class Slave:
    """An instantiated FMI 2.0 FMU (:func:`open_slave` picks the version). Values are set and
    read by variable name; every FMI call that returns error or fatal raises :class:`FmuError`;
    :meth:`step` returns False on discard."""

    fmi = 2

    def __init__(self, fmu: str | Path, name: str, logging_on: bool = True) -> None:
        self.path = Path(fmu)
        self.name = name
        self.description: ModelDescription = model_description(self.path)
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.log: list[str] = []
        self.time = 0.0
        try:
            self._unzip_dir = unpack(self.path)[0]
        except UnpackError as refused:
            raise FmuError(name, "unpack", 0.0, 4, [f"{self.path}: {refused}"]) from None
        # fmpy changes the process's working directory while it loads the library, and leaves it
        # there if the load fails: FMUs loaded from two threads at once (a sweep on threads) could
        # leave the process in another FMU's removed folder. One load at a time, and the folder put back.
        with _LOADING:
            work_dir = os.getcwd()
            try:
                self.fmu = self._fmpy_class()(
                    guid=self.description.guid,
                    unzipDirectory=self._unzip_dir,
                    modelIdentifier=self.description.coSimulation.modelIdentifier,
                    instanceName=name,
                )
            except Exception as error:  # noqa: BLE001 - fmpy raises a plain Exception when the library does not load
                release(self._unzip_dir)
                raise FmuError(self.name, "load", self.time, 4, [f"its binary does not load: {error}"]) from None
            finally:
                os.chdir(work_dir)
        try:
            self._instantiate(logging_on)
        except Exception as error:  # noqa: BLE001 - fmpy raises a plain Exception when instantiation fails
            release(self._unzip_dir)
            raise FmuError(self.name, self.CALLS["instantiate"], self.time, 4, [*self.log, str(error)]) from None

    #: the names of the FMI functions behind fmpy's methods of the same name in both versions
    CALLS = {
        "instantiate": "fmi2Instantiate",
        "exitInitializationMode": "fmi2ExitInitializationMode",
        "doStep": "fmi2DoStep",
        "terminate": "fmi2Terminate",
        "reset": "fmi2Reset",
    }
    #: the FMU state calls: ours -> (the FMI function, fmpy's method)
    STATE_CALLS = {
        "get": ("fmi2GetFMUstate", "getFMUstate"),
        "set": ("fmi2SetFMUstate", "setFMUstate"),
        "free": ("fmi2FreeFMUstate", "freeFMUstate"),
        "serialize": ("fmi2SerializeFMUstate", "serializeFMUstate"),
        "deserialize": ("fmi2DeSerializeFMUstate", "deSerializeFMUstate"),
    }

    def _fmpy_class(self) -> type:
        return FMU2Slave

    def _instantiate(self, logging_on: bool) -> None:
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = _LOGGER
        _LOGS.setdefault(self.name, []).append(self.log)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_libc.calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(_libc.free)
        try:
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(ctypes.byref(self._callbacks))
        except Exception:  # noqa: BLE001 - without the proxy, messages arrive unformatted
            pass
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging_on)

    def raw(self, name: str):  # noqa: ANN201 - a ctypes function of the FMU's library
        """The FMU library's own function ``name`` (``fmi2SetReal``, ...), for a per-step path
        without fmpy's checking wrapper. fmpy keeps these in a private table: this is the one
        place that reaches into it (fmpy is bounded in pyproject.toml; a test checks the table)."""
        return self.fmu._functions[name]

    def values_arguments(self, refs: ctypes.Array, n: int, values: ctypes.Array) -> tuple:
        """The arguments of the FMU's own set or get functions on ``n`` scalars, for the per-step
        path to call ``raw(name)(*arguments)`` with a tuple made once."""
        return (self.fmu.component, refs, n, values)

    def call_values(self, name: str, refs: ctypes.Array, n: int, values: ctypes.Array) -> int:
        """The FMU's own set or get function ``name`` on ``n`` values: its status."""
        return self.raw(name)(*self.values_arguments(refs, n, values))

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
        (:func:`values.convert`: ValueError with the reason); one set call per kind."""
        groups: dict[Kind, list[tuple[int, object]]] = {}
        for name, value in values.items():
            variable = self.variable(name)
            info = VariableInfo.of(variable, self.fmi)
            try:
                converted = info.convert(value)
            except ValueError as error:
                raise InputError(f"{self.name}.{name} {error}") from None
            groups.setdefault(info.kind, []).append((variable.valueReference, c_value(converted)))
        for kind, pairs in groups.items():
            refs = (fmi2ValueReference * len(pairs))(*(ref for ref, _ in pairs))
            data = (kind.ctype * len(pairs))(*(value for _, value in pairs))
            status = self.call_values(kind.setter, refs, len(pairs), data)
            if status > 1:
                raise self.failure(kind.setter, status, self.time)

    def get(self, names: Sequence[str]) -> list[Value]:
        """Values of any type by name (a Boolean as True or False, a String as str)."""
        found: list[Value] = [0.0] * len(names)
        groups: dict[Kind, list[int]] = {}
        for i, name in enumerate(names):
            groups.setdefault(VariableInfo.of(self.variable(name), self.fmi).kind, []).append(i)
        for kind, indices in groups.items():
            refs = self.value_references([names[i] for i in indices])
            data = (kind.ctype * len(indices))()
            status = self.call_values(kind.getter, refs, len(indices), data)
            if status > 1:
                raise self.failure(kind.getter, status, self.time)
            for i, value in zip(indices, data):
                found[i] = bool(value) if kind.name == "Boolean" else from_c(value)
        return found

    def get_one(self, name: str) -> Value:
        return self.get([name])[0]

    # --- life cycle -----------------------------------------------------------------------------

    def setup(self, start_time: float = 0.0, stop_time: float | None = None, tolerance: float | None = None) -> None:
        self.time = start_time
        self._call("fmi2SetupExperiment", lambda: self.fmu.setupExperiment(tolerance, start_time, stop_time))

    def enter_initialization(self) -> None:
        self._call("fmi2EnterInitializationMode", self.fmu.enterInitializationMode)

    def exit_initialization(self) -> None:
        self._call(self.CALLS["exitInitializationMode"], self.fmu.exitInitializationMode)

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
        """doStep from ``t`` over ``h``: True when done, False on a discard."""
        self.time = t
        try:
            self.fmu.doStep(t, h)
        except FMICallException as error:
            if error.status == 2:
                return False
            raise FmuError(self.name, self.CALLS["doStep"], t, error.status, self.log) from None
        self.time = t + h
        return True

    # --- FMU state ------------------------------------------------------------------------------

    def _state_call(self, which: str, *arguments: object) -> Any:  # fmpy's state handles and bytes
        call, method = self.STATE_CALLS[which]
        return self._call(call, lambda: getattr(self.fmu, method)(*arguments))

    def get_state(self) -> object:
        return self._state_call("get")

    def set_state(self, state: object) -> None:
        self._state_call("set", state)

    def free_state(self, state: object) -> None:
        self._state_call("free", state)

    def serialize_state(self, state: object) -> bytes:
        return self._state_call("serialize", state)

    def deserialize_state(self, data: bytes) -> object:
        return self._state_call("deserialize", data)

    # --- end --------------------------------------------------------------------------------------

    def terminate(self) -> None:
        self._call(self.CALLS["terminate"], self.fmu.terminate)

    def reset(self) -> None:
        """fmiXReset: the instance as if just instantiated (the standard's rule), its log emptied."""
        self._call(self.CALLS["reset"], self.fmu.reset)
        self.log.clear()
        self.time = 0.0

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
                release(self._unzip_dir)

    def __enter__(self) -> Slave:
        return self

    def __exit__(self, *_: object) -> None:
        self.free()


class Slave3(Slave):
    """An instantiated FMI 3.0 co-simulation FMU, with the same methods as :class:`Slave`: the
    same life cycle on FMI 3.0's calls (no fmi3SetupExperiment: its times go to
    fmi3EnterInitializationMode), each instance with a log callback of its own."""

    fmi = 3

    CALLS = {
        "instantiate": "fmi3InstantiateCoSimulation",
        "exitInitializationMode": "fmi3ExitInitializationMode",
        "doStep": "fmi3DoStep",
        "terminate": "fmi3Terminate",
        "reset": "fmi3Reset",
    }
    STATE_CALLS = {
        "get": ("fmi3GetFMUState", "getFMUState"),
        "set": ("fmi3SetFMUState", "setFMUState"),
        "free": ("fmi3FreeFMUState", "freeFMUState"),
        "serialize": ("fmi3SerializeFMUState", "serializeFMUState"),
        "deserialize": ("fmi3DeserializeFMUState", "deserializeFMUState"),
    }

    def _fmpy_class(self) -> type:
        from fmpy.fmi3 import FMU3Slave

        return FMU3Slave

    def _instantiate(self, logging_on: bool) -> None:
        self._experiment: tuple[float, float | None, float | None] = (0.0, None, None)
        log = self.log

        def logged(_environment: object, _status: int, _category: bytes, message: bytes) -> None:
            log.append(message.decode("utf-8", "replace") if message else "")

        self.fmu.instantiate(loggingOn=logging_on, logMessage=logged)  # fmpy keeps the callback alive

    def values_arguments(self, refs: ctypes.Array, n: int, values: ctypes.Array) -> tuple:
        """FMI 3.0's set and get take the number of values too (one scalar each: n again)."""
        return (self.fmu.component, refs, n, values, n)

    def setup(self, start_time: float = 0.0, stop_time: float | None = None, tolerance: float | None = None) -> None:
        self.time = start_time
        self._experiment = (start_time, stop_time, tolerance)

    def enter_initialization(self) -> None:
        start, stop, tolerance = self._experiment
        self._call(
            "fmi3EnterInitializationMode",
            lambda: self.fmu.enterInitializationMode(tolerance=tolerance, startTime=start, stopTime=stop),
        )


def open_slave(fmu: str | Path, name: str, logging_on: bool = True) -> Slave:
    """An instance of ``fmu`` named ``name``, of its FMI version (2.0 or 3.0)."""
    version = model_description(fmu).fmiVersion
    return (Slave3 if version.startswith("3") else Slave)(fmu, name, logging_on)
