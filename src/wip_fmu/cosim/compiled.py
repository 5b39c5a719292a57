"""The compiled executor: a step's plan (:mod:`.plan`) handed to the C loop of
``native/executor.c`` as arrays of structures, run for a chunk of steps per call, the recorded
rows written by the loop into the recorder's buffer and the sources' values computed ahead for the
chunk. It runs what :class:`~.plan.PythonSteps` runs, call for call, to the same bits.

It takes a system whose per-step values are numbers (no String port on the step path, no String
output recorded), whose sources drive Real inputs, and whose connections join values of one size;
for another, :func:`unsupported` says why and the master runs the Python executor.
"""

from __future__ import annotations

import ctypes
from typing import TYPE_CHECKING, Any

import numpy as np

from ..native import HERE, compiler
from ..native.cache import compiled
from . import plan_encoding as encoding
from .exchange import C_FUNCTION
from .plan import Call
from .plan_encoding import TYPE_CODES, Outcome
from .slave import StepFlagsError
from .system import Port

if TYPE_CHECKING:
    from .exchange import BoundSlave
    from .recorder import Recorder
    from .settings import TimeBase
    from .wiring import Wiring

#: the most steps of one call of the loop (the sources' table holds one more point)
CHUNK = 4096

_LIBRARY: list[Any] = []  # the loaded loop, once per process


def library() -> Any:
    """The compiled loop (compiled into the user's cache at its first use). NativeBuildError: no
    C compiler, or it failed."""
    if not _LIBRARY:
        import tempfile
        from pathlib import Path

        source = HERE / "executor.c"
        command = [*compiler(), "-shared", "-fPIC", "-O2", "-std=c11", "-ffp-contract=off", "-Wall"]
        with tempfile.TemporaryDirectory(prefix="wipfmu_plan_") as folder:
            header = Path(folder) / "executor_plan.h"  # the encoding's C side, written from its tables
            header.write_text(encoding.header())
            path = compiled("executor", [*command, "-o", "library.so", source.name], [source, header])
        loop = ctypes.CDLL(str(path))
        loop.wip_run.argtypes = [ctypes.POINTER(encoding.Plan), ctypes.POINTER(encoding.Cursor)]
        loop.wip_run.restype = ctypes.c_int
        _LIBRARY.append(loop)
    return _LIBRARY[0]


def unsupported(wiring: Wiring, recorder: Recorder) -> str | None:
    """Why the compiled executor cannot run ``wiring``'s system, or None."""
    if wiring.timing.active:
        return "the scenario's [timing] (a delay, a quantization) runs in the Python executor"
    if recorder.strings:
        return "a String output is recorded"
    for b in wiring.chain:
        functions = [b.do_step, *(f for c in b.channels.values() for f in (c.set, c.get))]
        if not all(isinstance(f, C_FUNCTION) for f in functions):
            return f"{b.slave.name}'s FMI functions are not C functions"
        for c in b.channels.values():
            if c.kind.ctype not in TYPE_CODES:
                return f"{b.slave.name} moves {c.kind.name} values"
            size = ctypes.sizeof(c.kind.ctype)
            for _, array, _ in c.links:
                if ctypes.sizeof(array._type_) != size:
                    return f"{b.slave.name}: a connection joins values of two sizes"
    for port in wiring.sources:
        c, _ = wiring.bound[port.component].channel(port.variable)
        if c.kind.ctype is not ctypes.c_double:
            return f"the source of {port} drives a {c.kind.name} input"
    return None


class CompiledSteps:
    """``calls`` run by the compiled loop, chunk by chunk, recording into ``recorder``'s rows."""

    name, reason = "compiled", ""

    def __init__(self, calls: list[Call], wiring: Wiring, recorder: Recorder, base: TimeBase) -> None:
        self.calls, self.wiring, self.recorder, self.base = calls, wiring, recorder, base
        self.loop = library().wip_run
        settings = base.settings
        self.sources = list(wiring.sources)
        self.columns = (encoding.Column * max(1, sum(len(i) for _, i in recorder.segments)))()
        n = 0
        for array, indices in recorder.segments:
            size = ctypes.sizeof(array._type_)
            for i in indices:
                self.columns[n] = encoding.Column(ctypes.addressof(array) + i * size, TYPE_CODES[array._type_])
                n += 1
        self.plan = encoding.Plan(
            settings.start, settings.step, settings.stop, base.last, 0.5 * settings.step,
            base.whole, base.steps, settings.every, 0, None, n, self.columns, len(self.sources),
        )  # fmt: skip
        self.cursor = encoding.Cursor()
        self.bind()

    def bind(self) -> None:
        """The C structures of the calls as the inputs' origins are now (again after an event)."""
        keep: list[Any] = []  # what the structures point into, alive as long as they are
        ops = (encoding.Instruction * len(self.calls))()
        columns = {port: j for j, port in enumerate(self.sources)}
        for number, call in enumerate(self.calls):
            b, c, op = call.bound, call.channel, ops[number]
            op.op, op.when, op.at_next = call.op, call.when, call.at == 1.0
            op.period, op.phase = call.period, call.phase
            op.instance = b.component.value if hasattr(b.component, "value") else b.component
            if c is None:
                op.function = ctypes.cast(b.do_step, ctypes.c_void_p).value
                continue
            function = c.set if call.action == "set" else c.get
            op.function = ctypes.cast(function, ctypes.c_void_p).value
            size = ctypes.sizeof(c.kind.ctype)
            refs, values = (c.in_refs, c.in_values) if call.action == "set" else (c.out_refs, c.out_values)
            op.refs = ctypes.addressof(refs) + call.start * ctypes.sizeof(refs._type_)
            op.values, op.n = ctypes.addressof(values) + call.start * size, call.n
            if call.action == "get":
                continue
            links, functions = call.links()
            copies = [encoding.Copy(i, size, ctypes.addressof(array) + j * size) for i, array, j in links]
            feeds = []
            for i, fn in functions:
                port = Port(b.slave.name, c.inputs[call.start + i])
                if port in self.wiring.overrides:  # a constant: the override's value, of the input's C type
                    value = c.kind.ctype(fn(0.0))
                    keep.append(value)
                    copies.append(encoding.Copy(i, size, ctypes.addressof(value)))
                else:
                    feeds.append(encoding.Feed(i, columns[port]))
            op.n_copies, op.copies = len(copies), (encoding.Copy * max(1, len(copies)))(*copies)
            op.n_feeds, op.feeds = len(feeds), (encoding.Feed * max(1, len(feeds)))(*feeds)
            keep += [op.copies, op.feeds]
        self.ops, self.keep = ops, keep
        self.plan.n_calls, self.plan.calls = len(self.calls), ops

    def table(self, k0: int, k_end: int) -> np.ndarray:
        """The sources' values at points ``k0`` to ``k_end`` (an override's value where one holds),
        at the times the Python executor computes."""
        point = self.base.point
        times = [point(k) for k in range(k0, k_end + 1)]
        table = np.empty((len(times), max(1, len(self.sources))))
        overrides = self.wiring.overrides
        for j, port in enumerate(self.sources):
            if port in overrides:
                table[:, j] = overrides[port]
            else:
                fn = self.wiring.sources[port]
                table[:, j] = [fn(t) for t in times]
        return table

    def run(self, k0: int, k_end: int) -> tuple[Outcome, int, BoundSlave | None]:
        """Steps ``k0`` to ``k_end`` - 1 (fewer when one is discarded or asks to end the run):
        (what ended them, the next step, the slave that discarded or asked). FmuError for a call
        that failed, after the rows before it are kept."""
        table = self.table(k0, k_end)
        rows, cursor = self.recorder.rows, self.cursor
        cursor.table, cursor.table_k0 = table.ctypes.data, k0
        cursor.k, cursor.k_end = k0, k_end
        while True:
            room = rows.room()
            cursor.rows, cursor.max_rows, cursor.rows_written = room.ctypes.data, len(room), 0
            outcome = self.loop(self.plan, cursor)
            rows.advance(cursor.rows_written)
            if outcome != Outcome.ROWS_FULL or cursor.k == k_end:
                break
        if outcome == Outcome.FAILED:
            call = self.calls[cursor.failed]
            t, t_next = self.base.point(cursor.k), self.base.point(cursor.k + 1)
            raise call.bound.slave.failure(call.name(), int(cursor.status), call.failure_time(t, t_next))
        if outcome == Outcome.UNEXPECTED:
            call = self.calls[cursor.failed]
            raise StepFlagsError(call.bound.slave.name, self.base.point(cursor.k), int(cursor.status))
        stopped = self.calls[cursor.failed].bound if outcome in (Outcome.DISCARDED, Outcome.TERMINATED) else None
        return Outcome(outcome), int(cursor.k), stopped
