"""The plan of one communication step: the FMI calls an algorithm makes, in order (a step of a
slave, a set or a get of one run of ports of one kind), each with when it runs (every step, only
at recorded points, only between them) and, for a component stepped at a multiple of the base
step, where in its own period (its step at the period's first base step, its exchange at the
last: :mod:`.plan_encoding`). Two executors run a plan: :class:`PythonSteps` here, the reference,
and the compiled loop of :mod:`.compiled`, which must give the same bits."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from .plan_encoding import Op, Outcome, Phase, When

if TYPE_CHECKING:
    from .exchange import BoundSlave, Channel
    from .recorder import Recorder
    from .settings import TimeBase
    from .timing import TimedStep
    from .wiring import Wiring

#: when a call runs
ALWAYS, RECORDED, UNRECORDED = When.ALWAYS, When.RECORDED, When.UNRECORDED
_STEPS, _SETS = frozenset({Op.STEP2, Op.STEP3}), frozenset({Op.SET2, Op.SET3})


@dataclass(frozen=True)
class Call:
    """One FMI call of a step: ``action`` "step" (doStep of ``bound``), "set" (inputs ``start`` to
    ``start + n`` of ``channel``, filled from their origins first, the sources' at the fraction
    ``at`` of the step: 0 at t, 1 at t + h) or "get" (outputs ``start`` to ``start + n``)."""

    action: str
    bound: BoundSlave
    channel: Channel | None = None
    start: int = 0
    n: int = 0
    at: float = 0.0
    when: int = ALWAYS
    #: a step the timing cuts (the plant's: :mod:`.timing`), run in its place
    timed: TimedStep | None = None
    #: the component's own period in base steps, and where in it the call runs
    period: int = 1
    phase: Phase = Phase.FIRST

    @property
    def op(self) -> Op:
        """Its kind."""
        return Op.of(self.action, self.bound.slave.fmi)

    def due(self, k: int, n: int) -> bool:
        """Whether it runs at base step ``k`` of ``n``."""
        if self.period == 1:
            return True
        return k % self.period == 0 if self.phase == Phase.FIRST else (k + 1) % self.period == 0 or k + 1 == n

    def name(self) -> str:
        """The FMI function it calls (for a failure's message)."""
        if self.channel is None:
            return f"fmi{self.bound.slave.fmi}DoStep"
        return self.channel.kind.setter if self.action == "set" else self.channel.kind.getter

    def failure_time(self, t: float, t_next: float) -> float:
        """The time a failure of this call is reported at: a step's start, a get's end, a set's sources' time."""
        fraction = 0.0 if self.channel is None else 1.0 if self.action == "get" else self.at
        return t_next if fraction == 1.0 else t + fraction * (t_next - t) if fraction else t

    def links(self) -> tuple[list, list]:
        """A set's origins within its run: (index, output array, index there), (index, function of time)."""
        c, start, end = self.channel, self.start, self.start + self.n
        assert c is not None
        links = [(i - start, array, j) for i, array, j in c.links if start <= i < end]
        return links, [(i - start, fn) for i, fn in c.functions if start <= i < end]


class PythonSteps:
    """A plan run call by call through ctypes with arguments prepared once: the reference executor.
    Its :meth:`run` is the compiled executor's (:class:`~.compiled.CompiledSteps`), so that the
    master has one run loop over either."""

    name = "python"

    def __init__(self, calls: list[Call], wiring: Wiring, recorder: Recorder, base: TimeBase, reason: str = "") -> None:
        self.calls, self.wiring, self.recorder, self.base = calls, wiring, recorder, base
        self.reason = reason  # why it runs where the compiled loop was asked
        self.may_terminate = [b for b in wiring.chain if b.slave.fmi == 3]  # fmi3DoStep's terminateSimulation
        self.bind()

    def run(self, k0: int, k_end: int) -> tuple[Outcome, int, BoundSlave | None]:
        """Steps ``k0`` to ``k_end`` - 1 (fewer when one is discarded or asks to end the run):
        (what ended them, the next step, the slave that discarded or asked); FmuError for a call
        that failed, the rows before it kept."""
        base, recorder, record_delays, asking = self.base, self.recorder, bool(self.wiring.delays), None
        whole, step, last, every, n = base.whole, base.settings.step, base.last, base.settings.every, base.steps
        for k in range(k0, k_end):
            t, t_next = base.point(k), base.point(k + 1)
            recorded = (k + 1) % every == 0 or k + 1 == n
            failed = self.step(k, t, step if k < whole else last, t_next, recorded)
            if failed is not None:
                return Outcome.DISCARDED, k, failed
            if record_delays:
                self.wiring.record(k + 1)
            if self.may_terminate:
                asking = next((b for b in self.may_terminate if b.terminate_asked), None)
            if recorded or asking is not None:
                recorder(t_next)
            if asking is not None:
                return Outcome.TERMINATED, k + 1, asking
        return Outcome.CHUNK_DONE, k_end, None

    def bind(self) -> None:
        """Prepare each call (again after the origins of the inputs changed: an event)."""
        from .exchange import lean_call, view  # not at import: the scenario's settings import the algorithms

        prepared: list[tuple[int, tuple]] = []
        for number, call in enumerate(self.calls):
            b, c, op = call.bound, call.channel, int(call.op)
            if c is None:
                if call.timed is not None:
                    call.timed.bind()
                prepared.append((call.when, (op, number, call.period, call.timed or b.step)))
                continue
            refs = view(c.in_refs if call.action == "set" else c.out_refs, call.start, call.n)
            values = view(c.in_values if call.action == "set" else c.out_values, call.start, call.n)
            function, arguments = lean_call(b.slave, c.set if call.action == "set" else c.get, refs, call.n, values)
            if call.action == "get":
                prepared.append((call.when, (op, number, call.period, function, arguments)))
            else:
                links, functions = call.links()
                entry = (op, number, call.period, function, arguments, values, links, functions, call.at)
                prepared.append((call.when, entry))
        self.unrecorded = [p for when, p in prepared if when != RECORDED]
        self.recorded = [p for when, p in prepared if when != UNRECORDED]

    def step(self, k: int, t: float, h: float, t_next: float, recorded: bool) -> BoundSlave | None:
        """Run the plan for base step ``k`` from ``t`` [s] by ``h`` to ``t_next``: the slave whose
        step was discarded, or None; FmuError for a call that failed."""
        calls, n = self.calls, self.base.steps
        for entry in self.recorded if recorded else self.unrecorded:
            code, number, period = entry[0], entry[1], entry[2]
            if period != 1 and not calls[number].due(k, n):
                continue
            if code in _STEPS:
                if not entry[3](t, h if period == 1 else self.base.span(k, period)):
                    return calls[number].bound
                continue
            if code in _SETS:
                _, _, _, function, arguments, values, links, functions, fraction = entry
                for i, array, j in links:
                    values[i] = array[j]
                at = t_next if fraction == 1.0 else t + fraction * h if fraction else t
                for i, fn in functions:
                    values[i] = fn(at)
                status = function(*arguments)
            else:
                status = entry[3](*entry[4])
            if status > 1:
                call = calls[number]
                raise call.bound.slave.failure(call.name(), status, call.failure_time(t, t_next))
        return None
