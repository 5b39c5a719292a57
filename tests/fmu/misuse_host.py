"""One misuse of an FMU, repeated in this process: ``python misuse_host.py FMU CASE [REPEATS]``.

Each repeat instantiates, misuses, checks that the call was refused (a non-OK status and a log
line naming the call), and frees. Prints ``ok`` after the last repeat; any crash of the host
shows as the process's exit status. The FMU may be of FMI 2.0 or 3.0: ``CASES`` hold for both,
on each version's calls; ``CASES3`` only for FMI 3.0, ``EXCHANGE`` for an FMI 3.0 Model
Exchange instance of the plant.
"""

from __future__ import annotations

import ctypes
import json
import math
import subprocess
import sys
from pathlib import Path

from fmpy.fmi1 import FMICallException

from wip_fmu.cosim.slave import FmuError, Slave, open_slave


def refused(slave: Slave, call: str, action) -> None:
    """``action`` must fail with a status of error (3) and a log line that names ``call``."""
    try:
        action()
    except (FmuError, FMICallException) as error:
        assert error.status == 3, (call, error.status)
        assert any(call in line for line in slave.log), (call, slave.log[-3:])
        return
    raise AssertionError(f"{call} was not refused")


def raw(slave: Slave, function: str, *args):
    status = slave.raw(function)(slave.fmu.component, *args)
    if status != 0:
        raise FMICallException(function, status)


def name(s: Slave, call: str) -> str:
    """The call of the slave's FMI version: ``DoStep`` is fmi2DoStep or fmi3DoStep."""
    return f"fmi{s.fmi}{call}"


def get_float_call(s: Slave) -> str:
    return "fmi3GetFloat64" if s.fmi == 3 else "fmi2GetReal"


def do_step(s: Slave, t: float, h: float) -> None:
    if s.fmi == 3:
        flags = [ctypes.c_bool() for _ in range(3)]
        last = ctypes.c_double()
        raw(s, "fmi3DoStep", t, h, True, *(ctypes.byref(f) for f in flags), ctypes.byref(last))
    else:
        raw(s, "fmi2DoStep", t, h, 1)


def get_floats(s: Slave, refs, n: int, values) -> None:
    if s.fmi == 3:
        raw(s, "fmi3GetFloat64", refs, n, values, n)
    else:
        raw(s, "fmi2GetReal", refs, n, values)


def stepping(slave: Slave) -> Slave:
    slave.initialize(0.0)
    assert slave.step(0.0, 1e-3)
    return slave


def step_with(h: float, t: float = 1e-3):
    return lambda s: refused(stepping(s), name(s, "DoStep"), lambda: do_step(s, t, h))


def bad_state(change):
    def case(s: Slave) -> None:
        stepping(s)
        state = json.loads(s.serialize_state(s.get_state()))
        change(state)
        call = s.STATE_CALLS["deserialize"][0]
        refused(s, call, lambda: s.deserialize_state(json.dumps(state).encode()))

    return case


def after_terminate(s: Slave) -> None:
    stepping(s).terminate()
    refused(s, name(s, "DoStep"), lambda: do_step(s, 1e-3, 1e-3))


def after_error(s: Slave) -> None:
    refused(stepping(s), name(s, "DoStep"), lambda: do_step(s, 0.5, 1e-3))
    refused(s, name(s, "DoStep"), lambda: do_step(s, 1e-3, 1e-3))  # not allowed in state Error


def set_output(s: Slave) -> None:
    output = next(v.name for v in s.description.modelVariables if v.causality == "output")
    refused(s, "fmi3SetFloat64" if s.fmi == 3 else "fmi2SetReal", lambda: s.set({output: 1.0}))


def unknown_reference(s: Slave) -> None:
    refs, values = (ctypes.c_uint32 * 1)(99999), (ctypes.c_double * 1)()
    refused(stepping(s), get_float_call(s), lambda: get_floats(s, refs, 1, values))


def null_arrays(s: Slave) -> None:
    refused(stepping(s), get_float_call(s), lambda: get_floats(s, None, 1, None))


def foreign_state(s: Slave) -> None:
    stepping(s)
    garbage = ctypes.c_void_p(0xDEADBEEF)
    call = s.STATE_CALLS["set"][0]
    refused(s, call, lambda: raw(s, call, garbage))


def get_before_initialization(s: Slave) -> None:
    refs, values = (ctypes.c_uint32 * 1)(0), (ctypes.c_double * 1)()
    refused(s, get_float_call(s), lambda: get_floats(s, refs, 1, values))


CASES = {
    "step-nan": step_with(math.nan),
    "step-inf": step_with(math.inf),
    "step-zero": step_with(0.0),
    "step-negative": step_with(-1e-3),
    "step-at-nan": step_with(1e-3, math.nan),
    "step-wrong-time": step_with(1e-3, 0.5),
    "step-before-initialization": lambda s: refused(s, name(s, "DoStep"), lambda: do_step(s, 0.0, 1e-3)),
    "step-in-initialization": lambda s: (
        s.setup(0.0),
        s.enter_initialization(),
        refused(s, name(s, "DoStep"), lambda: do_step(s, 0.0, 1e-3)),
    ),
    "step-after-terminate": after_terminate,
    "step-after-error": after_error,
    "set-output": set_output,
    "unknown-reference": unknown_reference,
    "null-arrays": null_arrays,
    "foreign-state": foreign_state,
    "get-before-initialization": get_before_initialization,
    "state-unknown-key": bad_state(lambda state: state.update(intruder=1.0)),
    "state-missing-key": bad_state(lambda state: state.pop("time")),
    "state-bad-value": bad_state(lambda state: state.update({k: -1.0 for k in ("max_step", "u_max") if k in state})),
    "state-wrong-type": bad_state(lambda state: state.update(time="noon")),
}


# --- FMI 3.0 only ---------------------------------------------------------------------------------


def type_without_variables(call: str, ctype, n: int = 1):
    """A getter or setter of a type the FMU has no variable of (Int8 ... UInt64, Float32, String)."""

    def case(s: Slave) -> None:
        refs, values = (ctypes.c_uint32 * n)(*range(n)), (ctype * n)()
        refused(stepping(s), call, lambda: raw(s, call, refs, n, values, n))

    return case


def event_mode_in_co_simulation(s: Slave) -> None:
    refused(stepping(s), "fmi3EnterEventMode", lambda: raw(s, "fmi3EnterEventMode"))


def exchange_call_in_co_simulation(s: Slave) -> None:
    n = ctypes.c_size_t()
    refused(
        stepping(s),
        "fmi3GetNumberOfContinuousStates",
        lambda: raw(s, "fmi3GetNumberOfContinuousStates", ctypes.byref(n)),
    )


def more_values_than_variables(call: str, ctype):
    """nValues must be what the value references hold: one each, all scalars here."""

    def case(s: Slave) -> None:
        refs, values = (ctypes.c_uint32 * 1)(0), (ctype * 2)()
        refused(stepping(s), call, lambda: raw(s, call, refs, 1, values, 2))

    return case


def after_error_only_restore(s: Slave) -> None:
    """After fmi3Error only fmi3SetFMUState, fmi3Reset and fmi3FreeInstance (section 2.2.3)."""
    stepping(s)
    saved = s.get_state()
    refused(s, "fmi3DoStep", lambda: do_step(s, 0.5, 1e-3))
    refs, values = (ctypes.c_uint32 * 1)(0), (ctypes.c_double * 1)()
    refused(s, "fmi3GetFloat64", lambda: get_floats(s, refs, 1, values))  # not allowed in state Error
    s.set_state(saved)
    assert s.step(1e-3, 1e-3)


def clock(s: Slave) -> None:
    refs, flags = (ctypes.c_uint32 * 1)(0), (ctypes.c_bool * 1)()
    refused(stepping(s), "fmi3GetClock", lambda: raw(s, "fmi3GetClock", refs, 1, flags))


def binary(s: Slave) -> None:
    refs, sizes, data = (ctypes.c_uint32 * 1)(0), (ctypes.c_size_t * 1)(), (ctypes.POINTER(ctypes.c_ubyte) * 1)()
    refused(stepping(s), "fmi3GetBinary", lambda: raw(s, "fmi3GetBinary", refs, 1, sizes, data, 1))


CASES3 = {
    "float32": type_without_variables("fmi3GetFloat32", ctypes.c_float),
    "int8": type_without_variables("fmi3SetInt8", ctypes.c_int8),
    "uint16": type_without_variables("fmi3GetUInt16", ctypes.c_uint16),
    "int32": type_without_variables("fmi3GetInt32", ctypes.c_int32),
    "uint64": type_without_variables("fmi3SetUInt64", ctypes.c_uint64),
    "string": type_without_variables("fmi3GetString", ctypes.c_char_p),
    "event-mode": event_mode_in_co_simulation,
    "exchange-call": exchange_call_in_co_simulation,
    "more-values-get": more_values_than_variables("fmi3GetFloat64", ctypes.c_double),
    "more-values-set": more_values_than_variables("fmi3SetFloat64", ctypes.c_double),
    "more-booleans-set": more_values_than_variables("fmi3SetBoolean", ctypes.c_bool),
    "after-error-restore": after_error_only_restore,
    "clock": clock,
    "binary": binary,
}


def _exchange(s) -> None:
    s.instantiate(logMessage=s.logged)
    s.enterInitializationMode(startTime=0.0)
    s.exitInitializationMode()
    s.updateDiscreteStates()
    s.enterContinuousTimeMode()


def _refused_me(s, call: str, action) -> None:
    try:
        action()
    except FMICallException as error:
        assert error.status == 3, (call, error.status)
        assert any(call in line for line in s.log), (call, s.log[-3:])
        return
    raise AssertionError(f"{call} was not refused")


def me_case(prepare, call: str, *args):
    """A Model Exchange misuse: ``prepare`` the instance, then ``call`` with ``args`` must be refused."""

    def case(s) -> None:
        prepare(s)
        function = getattr(s.dll, call)
        function.restype = ctypes.c_int

        def action() -> None:
            status = function(s.component, *args)
            if status != 0:
                raise FMICallException(call, status)

        _refused_me(s, call, action)

    return case


def _instantiated(s) -> None:
    s.instantiate(logMessage=s.logged)


def _states(n: int, value: float = 0.0):
    return (ctypes.c_double * n)(*([value] * n)), ctypes.c_size_t(n)


EXCHANGE = {
    "me-states-wrong-count": me_case(_exchange, "fmi3SetContinuousStates", *_states(3)),
    "me-states-nan": me_case(_exchange, "fmi3SetContinuousStates", *_states(4, math.nan)),
    "me-derivatives-wrong-count": me_case(_exchange, "fmi3GetContinuousStateDerivatives", *_states(5)),
    "me-states-in-event-mode": me_case(
        lambda s: (s.instantiate(logMessage=s.logged), s.enterInitializationMode(), s.exitInitializationMode()),
        "fmi3SetContinuousStates",
        *_states(4),
    ),
    "me-time-nan": me_case(_exchange, "fmi3SetTime", ctypes.c_double(math.nan)),
    "me-step": me_case(
        _exchange, "fmi3DoStep", ctypes.c_double(0.0), ctypes.c_double(1e-3), True, None, None, None, None
    ),
    "me-derivatives-before-initialization": me_case(_instantiated, "fmi3GetContinuousStateDerivatives", *_states(4)),
}


def _exchange_instance(fmu: str, instance: str):
    from fmpy import extract, read_model_description
    from fmpy.fmi3 import FMU3Model

    description = read_model_description(fmu)
    model = FMU3Model(
        guid=description.guid,
        unzipDirectory=extract(fmu),
        modelIdentifier=description.modelExchange.modelIdentifier,
        instanceName=instance,
    )
    model.log = []
    model.logged = lambda _env, _status, _category, message: model.log.append(message.decode())
    return model


def in_fresh_process(fmu: Path, case: str, repeats: int) -> None:
    """Run ``case`` ``repeats`` times on ``fmu`` in a new Python process, which must end normally
    and print ``ok`` (a crash of the host shows as its exit status)."""
    import os
    import tempfile

    command = [sys.executable, __file__, str(fmu), case, str(repeats)]
    with tempfile.TemporaryDirectory(prefix="wipfmu_misuse_") as scratch:  # what the case extracts goes with it
        env = {**os.environ, "TMPDIR": scratch}
        done = subprocess.run(command, capture_output=True, text=True, timeout=300, env=env)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr[-3000:]


def main(fmu: str, case: str, repeats: int) -> None:
    for k in range(repeats):
        if case in EXCHANGE:
            model = _exchange_instance(fmu, f"misuse{k}")
            EXCHANGE[case](model)
            model.freeInstance()
            continue
        with open_slave(fmu, f"misuse{k}") as slave:
            {**CASES, **CASES3}[case](slave)
    print("ok")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], int(sys.argv[3]) if len(sys.argv) > 3 else 50)
