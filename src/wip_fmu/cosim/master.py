"""The co-simulation master's execution: a run from start to stop on an integer time base, one
algorithm's step at each communication point, events before the step that starts there, the
recorder at the recorded points, every FMU status honoured, and the slaves freed at the end.

It follows the FMI calling sequence: instantiate, start values, setupExperiment, initialization
mode (inputs set and outputs read in dependency order), steps, terminate, free. The parts:
:mod:`.settings` (time base), :mod:`.algorithms` (Gauss-Seidel, Jacobi), :mod:`.events`,
:mod:`.recorder`, :mod:`.wiring` (the bound slaves and the exchange).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..errors import InputError
from ..files import OutputError
from ..native import NativeBuildError
from . import compiled
from .algorithms import ALGORITHMS, Algorithm
from .events import Event, EventSchedule
from .exchange import BoundSlave, Source
from .pacing import Pacer, StopRequested
from .plan import Call, PythonSteps
from .plan_encoding import Outcome
from .recorder import Recorder
from .result import Result
from .row_store import Rows
from .settings import Settings, TimeBase
from .slave import FmuError, open_slave
from .snapshot import Checkpoints, Snapshot, SnapshotError, check_capable, restore, take
from .system import Port, System
from .timing import Timing
from .wiring import Opener, Wiring

#: how many steps between calls of a run's progress function
PROGRESS_EVERY = 1000


def simulate(
    system: System,
    settings: Settings,
    sources: dict[str, Source] | None = None,
    events: list[Event] | None = None,
    progress: Callable[[float], None] | None = None,
    opener: Opener = open_slave,
    pacer: Pacer | None = None,
    timing: Timing | None = None,
    checkpoints: Checkpoints | None = None,
    resume: Snapshot | None = None,
) -> Result:
    """Run ``system`` from ``settings.start`` to ``settings.stop``; ``sources`` maps input ports
    (``component.variable``) to functions of time; ``opener`` instantiates each FMU; ``pacer``
    paces the communication points to the wall clock (:mod:`.pacing`; it may end the run at one,
    the results so far kept, status "interrupted"; its statistics in ``Result.pacing``); ``timing``:
    a controller's computation delay and the quantization of measurements (:mod:`.timing`);
    ``checkpoints``: a :class:`~.snapshot.Snapshot` of the whole system every so many steps;
    ``resume``: go on from one (of this system and these settings: SnapshotError otherwise),
    the result the same as the run's that never stopped."""
    result = _simulate(system, settings, sources, events, progress, opener, pacer, timing, checkpoints, resume)
    if pacer is not None:
        result.pacing = pacer.statistics()
    return result


def _simulate(
    system: System,
    settings: Settings,
    sources: dict[str, Source] | None,
    events: list[Event] | None,
    progress: Callable[[float], None] | None,
    opener: Opener,
    pacer: Pacer | None,
    timing: Timing | None,
    checkpoints: Checkpoints | None = None,
    resume: Snapshot | None = None,
) -> Result:
    problem = settings.problem()
    if problem is not None:
        raise InputError(f"settings: {problem[0]}: {problem[1]}")
    inputs = {Port.parse(k): v for k, v in (sources or {}).items()}
    for port in inputs:
        system.check_source(port)
    schedule = EventSchedule(system, events or [], settings.step)
    algorithm = ALGORITHMS[settings.algorithm]()
    wiring = Wiring(system, algorithm.order(system), inputs, opener, timing, (settings.start, settings.step))
    wiring.periods = _periods(system, settings, timing)
    recorder, steps = None, None
    base = TimeBase(settings)
    try:
        wiring.open()
        if checkpoints is not None or resume is not None:
            check_capable(wiring)
        recorder = Recorder(wiring)
        wiring.initialize(settings.start, settings.stop)
        recorder(settings.start)
        first = 0
        if resume is not None:
            _resumed(resume, wiring, schedule, recorder, base)
            first = resume.point
        steps = executor(wiring.split(algorithm.plan(wiring)), wiring, recorder, base)
        if pacer is not None:
            pacer.begin(base.point(first), settings.step)
        loop = _Loop(wiring, algorithm, schedule, recorder, base, progress, pacer, checkpoints, first)
        return _run(steps, loop)
    except StopRequested as stop:
        assert recorder is not None and steps is not None
        return _result(wiring, recorder, steps, "interrupted", stop.reason, stop.time)
    except FmuError as error:
        columns, data = (recorder.columns, recorder.rows.array()) if recorder else (["time"], Rows(1).array())
        strings = recorder.strings if recorder else {}
        used, reason = (steps.name, steps.reason) if steps is not None else ("python", "")
        return Result(
            columns, data, "error", str(error), error.time, wiring.guids(), strings=strings, executor=used,
            executor_reason=reason,
        )  # fmt: skip
    finally:
        wiring.close()


def _periods(system: System, settings: Settings, timing: Timing | None) -> dict[str, int]:
    """Component -> its period in base steps (``settings.rates``), each a component of ``system``."""
    periods = settings.periods
    unknown = sorted(set(periods) - set(system.interfaces))
    if unknown:
        raise InputError(f"settings: rates.{unknown[0]}: no component '{unknown[0]}' in the system")
    if timing is not None and timing.active and any(p != 1 for p in periods.values()):
        raise InputError("settings: rates: [timing] (a delay, a quantization) runs at one rate only, for now")
    return periods


#: a step plan's executor
Steps = compiled.CompiledSteps | PythonSteps


def executor(calls: list[Call], wiring: Wiring, recorder: Recorder, base: TimeBase) -> Steps:
    """The executor of ``calls`` the settings name: the compiled loop, or the Python reference
    where it cannot run (:func:`.compiled.unsupported`; no C compiler: the same bits, slower)."""
    reason = ""
    if base.settings.executor == "compiled":
        reason = compiled.unsupported(wiring, recorder) or ""
        if not reason:
            try:
                return compiled.CompiledSteps(calls, wiring, recorder, base)
            except (NativeBuildError, OutputError, OSError) as error:  # the same bits, slower
                reason = f"the compiled loop could not be built: {error}".splitlines()[0]
    return PythonSteps(calls, wiring, recorder, base, reason)


@dataclass(frozen=True)
class _Loop:
    """What a run's steps go through: the bound system, its algorithm and events, the recorder,
    the time base, and the progress function and pacer (None: none)."""

    wiring: Wiring
    algorithm: Algorithm
    schedule: EventSchedule
    recorder: Recorder
    base: TimeBase
    progress: Callable[[float], None] | None
    pacer: Pacer | None
    checkpoints: Checkpoints | None = None
    first: int = 0  # the first step (a resumed run's point)

    def checkpoint(self, k: int) -> None:
        """At point ``k`` (every step before it done), a snapshot when one is due there."""
        if self.checkpoints is not None and self.checkpoints.due(k, self.base.steps):
            snapshot = take(self.wiring, self.schedule.next, self.recorder, k, self.base.point(k))
            self.checkpoints.save(snapshot)


def _resumed(snapshot: Snapshot, wiring: Wiring, schedule: EventSchedule, recorder: Recorder, base: TimeBase) -> None:
    """The run set to go on from ``snapshot`` (a point of this run's time base)."""
    if not 0 < snapshot.point < base.steps or base.point(snapshot.point) != snapshot.time:
        raise SnapshotError(
            f"its point t = {snapshot.time:.9g} s (step {snapshot.point}) is none of this run's "
            f"(from {base.settings.start:g} s by {base.settings.step:g} s to {base.settings.stop:g} s)"
        )
    if snapshot.events_applied > len(schedule.events):
        raise SnapshotError(f"it applied {snapshot.events_applied} events; this run has {len(schedule.events)}")
    restore(snapshot, wiring, recorder)
    schedule.skip(snapshot.events_applied)


def _run(steps: Steps, loop: _Loop) -> Result:
    """The steps through either executor, in chunks that end before an event is due, after each
    progress point, at the next checkpoint and at most ``compiled.CHUNK`` long (one step when
    paced), the events applied at each chunk's start."""
    wiring, recorder, base, progress, pacer = loop.wiring, loop.recorder, loop.base, loop.progress, loop.pacer
    schedule, algorithm = loop.schedule, loop.algorithm
    k, n = loop.first, base.steps
    while k < n:
        t = base.point(k)
        replanned = schedule.apply(wiring, t)
        if replanned:
            steps.bind()
            algorithm.begin(wiring, t, replanned)
        k_end = min(n, k + compiled.CHUNK, schedule.first_due(base, k + 1))
        if progress is not None:
            k_end = min(k_end, -(-k // PROGRESS_EVERY) * PROGRESS_EVERY + 1)
        if pacer is not None:
            k_end = k + 1
        if loop.checkpoints is not None:
            k_end = min(k_end, loop.checkpoints.next_after(k))
        outcome, k, stopped = steps.run(k, k_end)
        if outcome == Outcome.DISCARDED and stopped is not None:
            return _discarded(wiring, recorder, steps, stopped, base.point(k), base.point(k))
        if outcome == Outcome.TERMINATED and stopped is not None:
            return _terminated(wiring, recorder, steps, stopped, base.point(k))
        if progress is not None and (k - 1) % PROGRESS_EVERY == 0:
            progress(base.point(k - 1))
        if pacer is not None:
            pacer(base.point(k))
        loop.checkpoint(k)
    return _result(wiring, recorder, steps, "completed", "", base.point(n))


def _discarded(
    wiring: Wiring, recorder: Recorder, steps: Steps, failed: BoundSlave, t: float, stop_time: float
) -> Result:
    """The run's result after ``failed`` discarded the step from ``t`` [s]."""
    log = failed.slave.log
    message = f"{failed.slave.name}: {log[-1] if log else 'fmi2DoStep returned discard'}"
    failed.pull(t)  # allowed after a discarded step: how the component stopped
    final = {f"{failed.slave.name}.{o}": value for o, value in failed.values().items()}
    return _result(wiring, recorder, steps, "discarded", message, stop_time, failed.slave.name, final)


def _terminated(wiring: Wiring, recorder: Recorder, steps: Steps, asking: BoundSlave, stop_time: float) -> Result:
    """The run's result after ``asking``'s step to ``stop_time`` [s] asked to end the simulation."""
    message = f"{asking.slave.name}: fmi3DoStep asked to terminate the simulation at t = {stop_time:.9g} s"
    return _result(wiring, recorder, steps, "terminated", message, stop_time, asking.slave.name)


def _result(
    wiring: Wiring,
    recorder: Recorder,
    steps: Steps,
    status: str,
    message: str,
    stop_time: float,
    stopped_by: str | None = None,
    final: dict[str, float | int | str] | None = None,
) -> Result:
    data = recorder.rows.array()
    return Result(
        recorder.columns,
        data,
        status,
        message,
        stop_time,
        wiring.guids(),
        stopped_by,
        final or {},
        recorder.strings,
        steps.name,
        steps.reason,
    )
