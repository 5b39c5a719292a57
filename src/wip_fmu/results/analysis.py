"""What a run shows: the true equivalent disturbance, the metrics and the expectations' verdicts.

Pure functions of a :class:`~wip_fmu.cosim.result.Result` and the :class:`~wip_fmu.scenario.Setup`
that produced it; no I/O. A metric whose columns the system does not have (a swapped FMU) is None.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from ..cosim.recording import Rows, Table
from ..cosim.result import Result
from ..cosim.system import Port
from ..cosim.values import Value, numeric
from ..model import observer, plant
from ..model.parameters import (
    NOMINAL_SUFFIX,
    STATE_NAMES,
    BodyWheel,
    Friction,
    body_names,
    from_parameters,
    initial_state,
)
from ..scenario import Expectation, Setup
from ..systems.paper import GROUND_CONTACT

#: |theta_b| below this for good counts as settled [rad]
SETTLED = 1e-3
TRUTH = ("truth.tau_d1", "truth.tau_d2")


def _input_column(columns: Mapping[str, np.ndarray], setup: Setup, port: Port) -> str | None:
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
    name = _input_column(columns, setup, port)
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
    """tau_d = M_hat q'' + N_hat - tau (eq. (7)) of the true plant at each recorded time, with the
    observer's nominal model: what the observer should estimate (columns ``TRUTH``), computed a
    chunk of rows at a time. No columns unless the plant is WipPlant and the observer WipObserver."""
    models = {name: interface.model_name for name, interface in setup.system.interfaces.items()}
    if models.get("plant") != "WipPlant" or models.get("observer") != "WipObserver":
        return Table([], [])
    true = setup.parameters("plant")
    body, friction = from_parameters(BodyWheel, true), from_parameters(Friction, true)
    nominal = from_parameters(BodyWheel, setup.parameters("observer"), body_names(NOMINAL_SUFFIX))
    accelerations = plant.bind_accelerations(body, friction)
    recorded = result.table
    inputs = [Port("plant", "u"), Port("plant", "tau_ex")]
    states = [f"plant.{n}" for n in STATE_NAMES[1:]]  # theta_b, omega_w, omega_b
    sources = [_input_column(recorded, setup, port) for port in inputs]
    truth = Rows(len(TRUTH))
    for chunk in recorded.chunks(list(dict.fromkeys(["time", *states, *filter(None, sources)]))):
        u, tau_ex = (input_series(chunk, setup, port).tolist() for port in inputs)
        rows = zip(*(chunk[name].tolist() for name in states), u, tau_ex)
        tau_d = np.empty((len(u), 2))
        for i, (theta_b, omega_w, omega_b, u_i, tau_ex_i) in enumerate(rows):
            alpha = accelerations(theta_b, omega_w, omega_b, u_i + tau_ex_i)
            tau_d[i] = observer.equivalent_disturbance(nominal, theta_b, omega_b, alpha, u_i)
        truth.extend(tau_d)
    return Table(list(TRUTH), [truth.array()])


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


def fell(result: Result) -> bool:
    """Whether the run stopped because the body reached the ground: the plant's own output, read
    after it discarded the step (never the text of its log)."""
    return result.status == "discarded" and result.final.get(GROUND_CONTACT) == 1.0


def metrics(result: Result, setup: Setup, truth: Table) -> dict[str, float | bool | None]:
    """The run's numbers (see the README, "Results"), in one pass over its rows a chunk at a time;
    a metric whose columns the run does not have is None."""
    table = result.table.joined(truth)
    controller = setup.parameters("controller") if "controller" in setup.system.interfaces else {}
    after_tf = setup.settings.start + float(controller.get("T_f", 0.0) or 0.0)
    phi = controller.get("phi")
    windows: dict[str, tuple[str, _Window]] = {
        "max_abs_theta_b": ("plant.theta_b", _Window()),
        "max_abs_theta_b_after_T_f": ("plant.theta_b", _Window(after=after_tf)),
        "max_abs_theta_b_after_1s": ("plant.theta_b", _Window(after=setup.settings.start + 1.0)),
        "max_abs_u": ("controller.u", _Window()),
    }
    entries: dict[str, tuple[str, Callable[[np.ndarray], np.ndarray], _Entry]] = {
        "settling_time": ("plant.theta_b", lambda x: np.abs(x) < SETTLED, _Entry())
    }
    if phi is not None:
        entries["boundary_layer_time"] = ("controller.s", lambda x: np.abs(x) <= float(phi), _Entry())
    errors: dict[str, tuple[str, str, _MeanSquare]] = {
        f"rms_tau_d{i}_error_after_T_f": (f"observer.tau_d{i}_hat", name, _MeanSquare(after_tf))
        for i, name in enumerate(TRUTH, start=1)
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
    out = {"fell": fell(result), "stop_time": result.stop_time} | {key: found.get(key) for key in METRICS[2:]}
    assert tuple(out) == METRICS, "analysis.METRICS must name what metrics() returns"
    return out


@dataclass(frozen=True)
class Verdict:
    """An expectation's verdict on a run: ``passed``, why (``detail``); ``judged`` False when the
    run says nothing of it (a run interrupted, or shortened before the expectation's window: it
    then neither passes nor fails, and ``passed`` is True so that it fails no run)."""

    expectation: str
    passed: bool
    detail: str
    judged: bool = True


def _verdict(expectation: Expectation, result: Result, window: _Window | None, last_time: float | None) -> Verdict:
    """Whether the run meets ``expectation``, given its variable's ``window`` over the run's rows
    that ended at ``last_time``; ``detail`` gives the value that decided it."""
    text = str(expectation)
    if result.status == "error":  # a run that went wrong decides nothing
        return Verdict(text, False, f"undecided: status error at t = {result.stop_time:g} s")
    if result.status == "interrupted":  # stopped by a signal: what it would have done is not known
        return Verdict(text, True, f"not judged: the run was interrupted at t = {result.stop_time:g} s", judged=False)
    if expectation.falls is not None:
        detail = f"status {result.status} at t = {result.stop_time:g} s"
        # "does not fall" asks for a run that went to its end, not only for no fall
        return Verdict(text, fell(result) if expectation.falls else result.complete, detail)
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
    return [_verdict(e, result, w, last_time) for e, w in zip(expectations, windows)]


def reference_error(result: Result, setup: Setup) -> float | None:
    """max |theta_b - theta_b of the monolithic continuous-time reference| over the run [rad]: what
    sampling costs. None unless the system is the paper's loop of our plant, observer and controller (one nominal
    model, the exact design: no authors' v(t), no input hold, no events, only tau_ex disturbed)."""
    from ..model.controller import TsmcGains
    from ..model.observer import ObserverGains
    from ..reference import ClosedLoop, simulate_reference

    models = {name: interface.model_name for name, interface in setup.system.interfaces.items()}
    if models != {"plant": "WipPlant", "observer": "WipObserver", "controller": "WipController"}:
        return None
    if setup.events or set(setup.sources) - {"plant.tau_ex"} or not len(result["time"]):
        return None
    plant_, observer_, controller_ = (setup.parameters(n) for n in ("plant", "observer", "controller"))
    nominal = from_parameters(BodyWheel, observer_, body_names(NOMINAL_SUFFIX))
    if nominal != from_parameters(BodyWheel, controller_, body_names(NOMINAL_SUFFIX)):
        return None
    if controller_["authors_v"] or observer_["hold_inputs"]:
        return None
    loop = ClosedLoop(
        body=from_parameters(BodyWheel, plant_),
        friction=from_parameters(Friction, plant_),
        nominal=nominal,
        gains=from_parameters(TsmcGains, controller_),
        observer_gains=from_parameters(ObserverGains, observer_).matrix,
        initial_state=initial_state(plant_),
        z0=(_real(observer_, "z1_0"), _real(observer_, "z2_0")),
        theta_b_desired=_real(controller_, "theta_b_desired"),
        u_max=_real(controller_, "u_max"),
    )
    start = setup.settings.start
    tau_ex = setup.sources.get("plant.tau_ex")
    times = result["time"] - start
    try:
        reference = simulate_reference(
            loop, (lambda t: tau_ex(t + start)) if tau_ex else (lambda t: 0.0), float(times[-1]), times
        )
    except RuntimeError:
        return None
    return float(np.max(np.abs(result["plant.theta_b"] - reference["theta_b"])))


def _real(values: Mapping[str, Value | None], name: str) -> float:
    """Parameter ``name`` of a component's ``values``, a number."""
    value = values[name]
    if not numeric(value):
        raise ValueError(f"parameter {name} is {value!r}, not a number")
    return float(value)
