"""What a run shows: the columns its template computes, the metrics and the expectations' verdicts.

Pure functions of a :class:`~wip_fmu.cosim.result.Result` and the :class:`~wip_fmu.scenario.Setup`
that produced it; no I/O. What a metric measures comes from the template's
:class:`~wip_fmu.systems.Measures`: a metric whose part the loop lacks is None (:func:`unmeasured`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from ..cosim.result import Result
from ..cosim.row_store import Table
from ..cosim.system import Port
from ..cosim.values import numeric
from ..scenario import Expectation, Setup
from ..systems import Measures

#: |theta_b| below this for good counts as settled [rad]
SETTLED = 1e-3


def input_column(columns: Mapping[str, np.ndarray], setup: Setup, port: Port) -> str | None:
    """The column that holds what input ``port`` gets: its own (a source's, overrides included)
    or its connection's source; None where it keeps its start value."""
    if str(port) in columns:
        return str(port)
    link = next((c.source for c in setup.system.connections if c.target == port), None)
    return None if link is None else str(link)


def input_series(columns: Mapping[str, np.ndarray], setup: Setup, port: Port) -> np.ndarray:
    """The value an input port gets at each time of ``columns`` (a table or a chunk of its rows):
    its source column, its connection's source column, or its start value; with the scenario's
    input overrides applied."""
    times = columns["time"]
    name = input_column(columns, setup, port)
    if name == str(port):
        return columns[name]  # a source column, overrides included
    if name is not None:
        values = np.array(columns[name], dtype=float)
    else:
        start = setup.parameters(port.component).get(port.variable)
        if start is None:
            start = setup.system.interfaces[port.component].variables[port.variable].start_value()
        values = np.full(len(times), float(start or 0.0))
    half_step = 0.5 * setup.settings.step
    for event in setup.events:
        if event.port == port and event.value is not None:
            later = [e.time for e in setup.events if e.port == port and e.time > event.time]
            values[(times >= event.time - half_step) & (times < min(later, default=math.inf) - half_step)] = event.value
    return values


def truth_columns(result: Result, setup: Setup) -> Table:
    """The columns a run's template computes from its rows (:attr:`Measures.truth`: the paper's
    loop, the true equivalent disturbance); none where it computes none."""
    compute = setup.template.measures.truth
    return Table([], []) if compute is None else compute(result, setup)


class _Window:
    """max |x|, max and min of a column over the times in [after, before], fed a chunk at a time
    (a NaN stays a NaN)."""

    def __init__(self, after: float = -math.inf, before: float = math.inf) -> None:
        self.after, self.before = after, before
        self.count, self.max_abs, self.max, self.min = 0, -math.inf, -math.inf, math.inf

    def add(self, times: np.ndarray, values: np.ndarray) -> None:
        part = values[(times >= self.after) & (times <= self.before)]
        if len(part):
            self.count += len(part)
            self.max_abs = float(np.maximum(self.max_abs, np.max(np.abs(part))))
            self.max = float(np.maximum(self.max, np.max(part)))
            self.min = float(np.minimum(self.min, np.min(part)))


class _Entry:
    """The first time from which a condition holds to the end (None if it does not hold at the
    end), fed a chunk at a time."""

    def __init__(self) -> None:
        self.since: float | None = None

    def add(self, times: np.ndarray, inside: np.ndarray) -> None:
        outside = np.flatnonzero(~inside)
        if len(outside) == 0:
            if self.since is None and len(times):
                self.since = float(times[0])
        else:
            self.since = float(times[outside[-1] + 1]) if outside[-1] + 1 < len(times) else None


class _MeanSquare:
    """The root mean square of a column over the times from ``after`` on, fed a chunk at a time."""

    def __init__(self, after: float) -> None:
        self.after, self.total, self.count = after, 0.0, 0

    def add(self, times: np.ndarray, values: np.ndarray) -> None:
        part = values[times >= self.after]
        self.total += float(np.sum(part**2))
        self.count += len(part)

    @property
    def value(self) -> float | None:
        return math.sqrt(self.total / self.count) if self.count else None


#: what :func:`metrics` returns for a run, in this order (runs.csv's columns follow it)
METRICS = (
    "fell",
    "stop_time",
    "max_abs_theta_b",
    "max_abs_theta_b_after_T_f",
    "max_abs_theta_b_after_1s",
    "settling_time",
    "max_abs_u",
    "boundary_layer_time",
    "rms_tau_d1_error_after_T_f",
    "rms_tau_d2_error_after_T_f",
)
#: what a sweep adds to each run's metrics: :func:`reference_error` and the run's wall time [s]
SWEEP_METRICS = ("reference_error", "wall_time")
#: each metric's unit (``fell`` has none)
UNITS = {
    "stop_time": "s",
    "max_abs_theta_b": "rad",
    "max_abs_theta_b_after_T_f": "rad",
    "max_abs_theta_b_after_1s": "rad",
    "settling_time": "s",
    "max_abs_u": "N.m",
    "boundary_layer_time": "s",
    "rms_tau_d1_error_after_T_f": "N.m",
    "rms_tau_d2_error_after_T_f": "N.m",
    "reference_error": "rad",
    "wall_time": "s",
}


def fell(result: Result, setup: Setup) -> bool:
    """Whether the run stopped because the body reached the ground: the template's ground-contact
    output, read after the plant discarded the step (never the text of its log)."""
    ground = setup.template.ground_contact
    return ground is not None and result.status == "discarded" and result.final.get(ground) == 1.0


def _seconds(setup: Setup, name: str | None) -> float:
    """Parameter ``component.parameter`` as a time [s]; 0 where the loop has none."""
    value = setup.parameter(name)
    return float(value) if numeric(value) else 0.0


def metrics(result: Result, setup: Setup, truth: Table) -> dict[str, float | bool | None]:
    """The run's numbers (see the README, "Results"), in one pass over its rows a chunk at a time,
    from the columns the template's :class:`~wip_fmu.systems.Measures` names; a metric whose part
    the loop does not give, or whose column the run does not have, is None (:func:`unmeasured`)."""
    table = result.table.joined(truth)
    measures = setup.template.measures
    after_tf = setup.settings.start + _seconds(setup, measures.design_time)
    # a part the loop lacks reads column "", which no table has
    column = {metric: tuple(c or "" for c in columns) for metric, (_, columns) in _parts(measures).items()}
    windows: dict[str, tuple[str, _Window]] = {
        "max_abs_theta_b": (column["max_abs_theta_b"][0], _Window()),
        "max_abs_theta_b_after_T_f": (column["max_abs_theta_b_after_T_f"][0], _Window(after=after_tf)),
        "max_abs_theta_b_after_1s": (column["max_abs_theta_b_after_1s"][0], _Window(setup.settings.start + 1.0)),
        "max_abs_u": (column["max_abs_u"][0], _Window()),
    }
    entries: dict[str, tuple[str, Callable[[np.ndarray], np.ndarray], _Entry]] = {
        "settling_time": (column["settling_time"][0], lambda x: np.abs(x) < SETTLED, _Entry())
    }
    layer = setup.parameter(measures.sliding[1]) if measures.sliding else None
    if numeric(layer):
        phi = float(layer)
        entries["boundary_layer_time"] = (column["boundary_layer_time"][0], lambda x: np.abs(x) <= phi, _Entry())
    errors = {
        metric: (column[metric][0], column[metric][1], _MeanSquare(after_tf))
        for metric in ("rms_tau_d1_error_after_T_f", "rms_tau_d2_error_after_T_f")
    }
    windows = {k: v for k, v in windows.items() if v[0] in table}
    entries = {k: v for k, v in entries.items() if v[0] in table}
    errors = {k: v for k, v in errors.items() if v[0] in table and v[1] in table}
    names = {"time", *(v[0] for v in windows.values()), *(v[0] for v in entries.values())}
    names |= {name for estimate, true, _ in errors.values() for name in (estimate, true)}
    for chunk in table.chunks(sorted(names)):
        times = chunk["time"]
        for name, window in windows.values():
            window.add(times, chunk[name])
        for name, inside, entry in entries.values():
            entry.add(times, inside(chunk[name]))
        for estimate, true, mean_square in errors.values():
            mean_square.add(times, chunk[estimate] - chunk[true])
    found = {key: window.max_abs if window.count else None for key, (_, window) in windows.items()}
    found |= {key: entry.since for key, (_, _, entry) in entries.items()}
    found |= {key: mean_square.value for key, (_, _, mean_square) in errors.items()}
    out = {"fell": fell(result, setup), "stop_time": result.stop_time} | {key: found.get(key) for key in METRICS[2:]}
    assert tuple(out) == METRICS, "analysis.METRICS must name what metrics() returns"
    return out


Part = tuple[str, tuple[str | None, ...]]


def _parts(measures: Measures) -> dict[str, Part]:
    """Metric -> what of the loop it measures and the columns it reads (None: the loop has none)."""
    angle: Part = ("angle", (measures.angle,))
    torque: Part = ("actuator command", (measures.torque,))
    sliding: Part = ("sliding variable with a boundary layer", (measures.sliding[0] if measures.sliding else None,))
    parts = {name: angle for name in METRICS[2:5]} | {"settling_time": angle, "max_abs_u": torque}
    parts["boundary_layer_time"] = sliding
    for i, name in enumerate(METRICS[-2:]):
        pair: tuple[str | None, ...] = measures.estimates[i] if i < len(measures.estimates) else (None, None)
        parts[name] = ("estimate with its true value", pair)
    return parts


def unmeasured(setup: Setup, table: Table) -> dict[str, str]:
    """Why a metric is None for every run of this setup: what its template's loop does not give,
    or a column the run's ``table`` (results.csv's columns) does not have. A metric not named here
    that is None is a result: the run never settled, or never entered the boundary layer for good."""
    why = {}
    for metric, (what, columns) in _parts(setup.template.measures).items():
        if None in columns:
            why[metric] = f"the {setup.template.name} loop has no {what}"
        elif any(column not in table for column in columns):
            missing = next(column for column in columns if column not in table)
            why[metric] = f"the run has no column {missing}"
    return why


@dataclass(frozen=True)
class Verdict:
    """An expectation's verdict on a run: ``passed``, why (``detail``); ``judged`` False when the
    run says nothing of it (a run interrupted, or shortened before the expectation's window: it
    then neither passes nor fails, and ``passed`` is True so that it fails no run)."""

    expectation: str
    passed: bool
    detail: str
    judged: bool = True


def _verdict(
    expectation: Expectation, result: Result, fallen: bool, window: _Window | None, last_time: float | None
) -> Verdict:
    """Whether the run meets ``expectation``, given whether it ``fallen`` (:func:`fell`) and its
    variable's ``window`` over the run's rows that ended at ``last_time``; ``detail`` gives the
    value that decided it."""
    text = str(expectation)
    if result.status == "error":  # a run that went wrong decides nothing
        return Verdict(text, False, f"undecided: status error at t = {result.stop_time:g} s")
    if result.status == "interrupted":  # stopped by a signal: what it would have done is not known
        return Verdict(text, True, f"not judged: the run was interrupted at t = {result.stop_time:g} s", judged=False)
    if expectation.falls is not None:
        detail = f"status {result.status} at t = {result.stop_time:g} s"
        # "does not fall" asks for a run that went to its end, not only for no fall
        return Verdict(text, fallen if expectation.falls else result.complete, detail)
    assert window is not None  # an expectation on a variable has its window (verdicts)
    short = expectation.before is not None and (last_time is None or last_time < expectation.before - 1e-12)
    if (short or not window.count) and result.complete:  # a run shortened to look (--stop): not its window
        return Verdict(
            text, True, f"not judged: the run ended at {result.stop_time:g} s, before its window", judged=False
        )
    if short or not window.count:
        return Verdict(text, False, f"the run stopped at {result.stop_time:g} s, before the window ends")
    failures = []
    if expectation.max_abs is not None and window.max_abs > expectation.max_abs:
        failures.append(f"max |x| = {window.max_abs:.4g}")
    if expectation.max is not None and window.max > expectation.max:
        failures.append(f"max = {window.max:.4g}")
    if expectation.min is not None and window.min < expectation.min:
        failures.append(f"min = {window.min:.4g}")
    if not result.complete and expectation.before is None:
        failures.append(f"the run stopped at {result.stop_time:g} s")
    if failures:
        return Verdict(text, False, "; ".join(failures))
    return Verdict(text, True, f"max |x| = {window.max_abs:.4g}, range [{window.min:.4g}, {window.max:.4g}]")


def verdicts(setup: Setup, result: Result, truth: Table) -> list[Verdict]:
    """Every expectation of the scenario, in one pass over the run's rows a chunk at a time; with
    none about falling, "does not fall" is implied."""
    table = result.table.joined(truth)
    expectations = list(setup.scenario.expectations)
    if not any(e.falls is not None for e in expectations):
        expectations.insert(0, Expectation("(implied)", falls=False))
    windows = [
        None
        if e.variable is None
        else _Window(
            -math.inf if e.after is None else e.after - 1e-12, math.inf if e.before is None else e.before + 1e-12
        )
        for e in expectations
    ]
    watched = [(e.variable, w) for e, w in zip(expectations, windows) if w is not None and e.variable is not None]
    last_time = None
    for chunk in table.chunks(sorted({"time", *(name for name, _ in watched)})):
        for name, window in watched:
            window.add(chunk["time"], chunk[name])
        last_time = float(chunk["time"][-1])
    fallen = fell(result, setup)
    return [_verdict(e, result, fallen, w, last_time) for e, w in zip(expectations, windows)]


def reference_error(result: Result, setup: Setup) -> float | None:
    """max |angle - the template's monolithic continuous-time reference| over the run [rad]: what
    sampling costs (:attr:`Measures.reference_error`); None where the template has no reference or
    it does not apply to this run."""
    compute = setup.template.measures.reference_error
    return None if compute is None or not len(result["time"]) else compute(result, setup)
