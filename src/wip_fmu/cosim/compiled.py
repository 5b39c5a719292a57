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
from .exchange import C_FUNCTION
from .plan import Call
from .system import Port

if TYPE_CHECKING:
    from .recorder import Recorder
    from .settings import TimeBase
    from .wiring import Wiring

#: the most steps of one call of the loop (the sources' table holds one more point)
CHUNK = 4096

_OPS = {("step", 2): 0, ("step", 3): 1, ("set", 2): 2, ("get", 2): 3, ("set", 3): 4, ("get", 3): 5}
_TYPES = {
    ctypes.c_double: 0, ctypes.c_float: 1, ctypes.c_int8: 2, ctypes.c_uint8: 3, ctypes.c_int16: 4,
    ctypes.c_uint16: 5, ctypes.c_int32: 6, ctypes.c_uint32: 7, ctypes.c_int64: 8, ctypes.c_uint64: 9,
    ctypes.c_bool: 10,
}  # fmt: skip
#: what wip_run returns
CHUNK_DONE, ROWS_FULL, DISCARDED, FAILED = 0, 1, 2, 3


class _Copy(ctypes.Structure):
    _fields_ = [("to", ctypes.c_int64), ("size", ctypes.c_int64), ("source", ctypes.c_void_p)]


class _Feed(ctypes.Structure):
    _fields_ = [("to", ctypes.c_int64), ("column", ctypes.c_int64)]


class _Op(ctypes.Structure):
    _fields_ = [
        ("code", ctypes.c_int32), ("when", ctypes.c_int32), ("at_next", ctypes.c_int32), ("pad", ctypes.c_int32),
        ("function", ctypes.c_void_p), ("instance", ctypes.c_void_p), ("refs", ctypes.c_void_p),
        ("n", ctypes.c_size_t), ("values", ctypes.c_void_p),
        ("n_copies", ctypes.c_int64), ("copies", ctypes.POINTER(_Copy)),
        ("n_feeds", ctypes.c_int64), ("feeds", ctypes.POINTER(_Feed)),
    ]  # fmt: skip


class _Column(ctypes.Structure):
    _fields_ = [("source", ctypes.c_void_p), ("type", ctypes.c_int64)]


class _Plan(ctypes.Structure):
    _fields_ = [
        ("start", ctypes.c_double), ("step", ctypes.c_double), ("stop", ctypes.c_double),
        ("last", ctypes.c_double), ("half", ctypes.c_double),
        ("whole", ctypes.c_int64), ("n", ctypes.c_int64), ("every", ctypes.c_int64),
        ("n_ops", ctypes.c_int64), ("ops", ctypes.POINTER(_Op)),
        ("n_columns", ctypes.c_int64), ("columns", ctypes.POINTER(_Column)),
        ("n_sources", ctypes.c_int64),
    ]  # fmt: skip


class _Cursor(ctypes.Structure):
    _fields_ = [
        ("k", ctypes.c_int64), ("k_end", ctypes.c_int64),
        ("table", ctypes.c_void_p), ("table_k0", ctypes.c_int64),
        ("rows", ctypes.c_void_p), ("max_rows", ctypes.c_int64), ("rows_written", ctypes.c_int64),
        ("failed_op", ctypes.c_int64), ("status", ctypes.c_int64),
    ]  # fmt: skip


_LIBRARY: list[Any] = []  # the loaded loop, once per process


def library() -> Any:
    """The compiled loop (compiled into the user's cache at its first use). NativeBuildError: no
    C compiler, or it failed."""
    if not _LIBRARY:
        source = HERE / "executor.c"
        command = [*compiler(), "-shared", "-fPIC", "-O2", "-std=c11", "-ffp-contract=off", "-Wall"]
        path = compiled("executor", [*command, "-o", "library.so", source.name], [source])
        loop = ctypes.CDLL(str(path))
        loop.wip_run.argtypes = [ctypes.POINTER(_Plan), ctypes.POINTER(_Cursor)]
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
            if c.kind.ctype not in _TYPES:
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
        self.columns = (_Column * max(1, sum(len(i) for _, i in recorder.segments)))()
        n = 0
        for array, indices in recorder.segments:
            size = ctypes.sizeof(array._type_)
            for i in indices:
                self.columns[n] = _Column(ctypes.addressof(array) + i * size, _TYPES[array._type_])
                n += 1
        self.plan = _Plan(
            settings.start, settings.step, settings.stop, base.last, 0.5 * settings.step,
            base.whole, base.steps, settings.every, 0, None, n, self.columns, len(self.sources),
        )  # fmt: skip
        self.cursor = _Cursor()
        self.bind()

    def bind(self) -> None:
        """The C structures of the calls as the inputs' origins are now (again after an event)."""
        keep: list[Any] = []  # what the structures point into, alive as long as they are
        ops = (_Op * len(self.calls))()
        columns = {port: j for j, port in enumerate(self.sources)}
        for number, call in enumerate(self.calls):
            b, c, op = call.bound, call.channel, ops[number]
            op.code, op.when, op.at_next = _OPS[(call.action, b.slave.fmi)], call.when, call.at == 1.0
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
            copies = [_Copy(i, size, ctypes.addressof(array) + j * size) for i, array, j in links]
            feeds = []
            for i, fn in functions:
                port = Port(b.slave.name, c.inputs[call.start + i])
                if port in self.wiring.overrides:  # a constant: the override's value, of the input's C type
                    value = c.kind.ctype(fn(0.0))
                    keep.append(value)
                    copies.append(_Copy(i, size, ctypes.addressof(value)))
                else:
                    feeds.append(_Feed(i, columns[port]))
            op.n_copies, op.copies = len(copies), (_Copy * max(1, len(copies)))(*copies)
            op.n_feeds, op.feeds = len(feeds), (_Feed * max(1, len(feeds)))(*feeds)
            keep += [op.copies, op.feeds]
        self.ops, self.keep = ops, keep
        self.plan.n_ops, self.plan.ops = len(self.calls), ops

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

    def run(self, k0: int, k_end: int) -> tuple[int, int, Call | None]:
        """Steps ``k0`` to ``k_end`` - 1 (fewer when one is discarded): (what ended them, the next
        step, the call discarded). FmuError for a call that failed, after the rows before it are kept."""
        table = self.table(k0, k_end)
        rows, cursor = self.recorder.rows, self.cursor
        cursor.table, cursor.table_k0 = table.ctypes.data, k0
        cursor.k, cursor.k_end = k0, k_end
        while True:
            room = rows.room()
            cursor.rows, cursor.max_rows, cursor.rows_written = room.ctypes.data, len(room), 0
            outcome = self.loop(self.plan, cursor)
            rows.advance(cursor.rows_written)
            if outcome != ROWS_FULL or cursor.k == k_end:
                break
        if outcome == FAILED:
            call = self.calls[cursor.failed_op]
            t, t_next = self.base.point(cursor.k), self.base.point(cursor.k + 1)
            raise call.bound.slave.failure(call.name(), int(cursor.status), call.failure_time(t, t_next))
        return outcome, int(cursor.k), self.calls[cursor.failed_op] if outcome == DISCARDED else None
