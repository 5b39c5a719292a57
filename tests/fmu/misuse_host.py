"""One misuse of an FMU, repeated in this process: ``python misuse_host.py FMU CASE [REPEATS]``.

Each repeat instantiates, misuses, checks that the call was refused (a non-OK status and a log
line naming the call), and frees. Prints ``ok`` after the last repeat; any crash of the host
shows as the process's exit status.
"""

from __future__ import annotations

import ctypes
import json
import math
import sys

from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Real, fmi2ValueReference

from wip_fmu.cosim.slave import FmuError, Slave


def refused(slave: Slave, call: str, action) -> None:  # noqa: ANN001
    """``action`` must fail with a status of error (3) and a log line that names ``call``."""
    try:
        action()
    except (FmuError, FMICallException) as error:
        assert error.status == 3, (call, error.status)
        assert any(call in line for line in slave.log), (call, slave.log[-3:])
        return
    raise AssertionError(f"{call} was not refused")


def raw(slave: Slave, function: str, *args):  # noqa: ANN001, ANN202
    status = slave.raw(function)(slave.fmu.component, *args)
    if status != 0:
        raise FMICallException(function, status)


def stepping(slave: Slave) -> Slave:
    slave.initialize(0.0)
    assert slave.step(0.0, 1e-3)
    return slave


def step_with(h: float, t: float = 1e-3):  # noqa: ANN202
    return lambda s: refused(stepping(s), "fmi2DoStep", lambda: raw(s, "fmi2DoStep", t, h, 1))


def bad_state(change):  # noqa: ANN001, ANN202
    def case(s: Slave) -> None:
        stepping(s)
        state = json.loads(s.serialize_state(s.get_state()))
        change(state)
        refused(s, "fmi2DeSerializeFMUstate", lambda: s.deserialize_state(json.dumps(state).encode()))

    return case


def after_terminate(s: Slave) -> None:
    stepping(s).terminate()
    refused(s, "fmi2DoStep", lambda: raw(s, "fmi2DoStep", 1e-3, 1e-3, 1))


def after_error(s: Slave) -> None:
    refused(stepping(s), "fmi2DoStep", lambda: raw(s, "fmi2DoStep", 0.5, 1e-3, 1))
    refused(s, "fmi2DoStep", lambda: raw(s, "fmi2DoStep", 1e-3, 1e-3, 1))  # not allowed in state Error


def set_output(s: Slave) -> None:
    output = next(v.name for v in s.description.modelVariables if v.causality == "output")
    refused(s, "fmi2SetReal", lambda: s.set({output: 1.0}))


def unknown_reference(s: Slave) -> None:
    refs, values = (fmi2ValueReference * 1)(99999), (fmi2Real * 1)()
    refused(stepping(s), "fmi2GetReal", lambda: raw(s, "fmi2GetReal", refs, 1, values))


def null_arrays(s: Slave) -> None:
    refused(stepping(s), "fmi2GetReal", lambda: raw(s, "fmi2GetReal", None, 1, None))


def foreign_state(s: Slave) -> None:
    stepping(s)
    garbage = ctypes.c_void_p(0xDEADBEEF)
    refused(s, "fmi2SetFMUstate", lambda: raw(s, "fmi2SetFMUstate", garbage))


def get_before_initialization(s: Slave) -> None:
    refs, values = (fmi2ValueReference * 1)(0), (fmi2Real * 1)()
    refused(s, "fmi2GetReal", lambda: raw(s, "fmi2GetReal", refs, 1, values))


CASES = {
    "step-nan": step_with(math.nan),
    "step-inf": step_with(math.inf),
    "step-zero": step_with(0.0),
    "step-negative": step_with(-1e-3),
    "step-at-nan": step_with(1e-3, math.nan),
    "step-wrong-time": step_with(1e-3, 0.5),
    "step-before-initialization": lambda s: refused(s, "fmi2DoStep", lambda: raw(s, "fmi2DoStep", 0.0, 1e-3, 1)),
    "step-in-initialization": lambda s: (
        s.setup(0.0),
        s.enter_initialization(),
        refused(s, "fmi2DoStep", lambda: raw(s, "fmi2DoStep", 0.0, 1e-3, 1)),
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


def main(fmu: str, case: str, repeats: int) -> None:
    for k in range(repeats):
        with Slave(fmu, f"misuse{k}") as slave:
            CASES[case](slave)
    print("ok")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], int(sys.argv[3]) if len(sys.argv) > 3 else 50)
