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

from .algorithms import ALGORITHMS, Algorithm
from .events import Event, EventSchedule
from .exchange import Source
from .recorder import Recorder
from .recording import Rows
from .result import Result
from .settings import Settings, TimeBase
from .slave import FmuError, open_slave
from .system import Port, System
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
) -> Result:
    """Run ``system`` from ``settings.start`` to ``settings.stop``; ``sources`` maps input ports
    (``component.variable``) to functions of time; ``opener`` instantiates each FMU."""
    problem = settings.problem()
    if problem is not None:
        raise ValueError(f"settings: {problem[0]}: {problem[1]}")
    inputs = {Port.parse(k): v for k, v in (sources or {}).items()}
    for port in inputs:
        system.check_source(port)
    schedule = EventSchedule(system, events or [], settings.step)
    algorithm = ALGORITHMS[settings.algorithm]()
    wiring = Wiring(system, algorithm.order(system), inputs, opener)
    recorder = None
    try:
        wiring.open()
        recorder = Recorder(wiring)
        wiring.initialize(settings.start, settings.stop)
        recorder(settings.start)
        return _run(wiring, algorithm, schedule, recorder, TimeBase(settings), progress)
    except FmuError as error:
        columns, data = (recorder.columns, recorder.rows.array()) if recorder else (["time"], Rows(1).array())
        strings = recorder.strings if recorder else {}
        return Result(columns, data, "error", str(error), error.time, wiring.guids(), strings=strings)
    finally:
        wiring.close()


def _run(
    wiring: Wiring,
    algorithm: Algorithm,
    schedule: EventSchedule,
    recorder: Recorder,
    base: TimeBase,
    progress: Callable[[float], None] | None,
) -> Result:
    """The steps from the initialized point on, to the stop or a discarded step."""
    stop_time = base.settings.start
    algorithm.bind(wiring)
    step, apply = algorithm.step, schedule.apply
    for k, t, h, t_next, recorded in base.points():
        failed = step(t, h, t_next, recorded, apply(wiring, t))
        if failed is not None:
            log = failed.slave.log
            message = f"{failed.slave.name}: {log[-1] if log else 'fmi2DoStep returned discard'}"
            failed.pull(t)  # allowed after a discarded step: how the component stopped
            final = {f"{failed.slave.name}.{o}": value for o, value in failed.values().items()}
            return _result(wiring, recorder, "discarded", message, stop_time, failed.slave.name, final)
        stop_time = t_next
        if recorded:
            recorder(stop_time)
        if progress is not None and k % PROGRESS_EVERY == 0:
            progress(t)
    return _result(wiring, recorder, "completed", "", stop_time)


def _result(
    wiring: Wiring,
    recorder: Recorder,
    status: str,
    message: str,
    stop_time: float,
    stopped_by: str | None = None,
    final: dict[str, float | int | str] | None = None,
) -> Result:
    data = recorder.rows.array()
    return Result(
        recorder.columns, data, status, message, stop_time, wiring.guids(), stopped_by, final or {}, recorder.strings
    )
