"""What a run shows: the true equivalent disturbance, the metrics and the expectations' verdicts.

Pure functions of a :class:`~wip_fmu.cosim.master.Result` and the :class:`~wip_fmu.scenario.Setup`
that produced it; no I/O. A metric whose columns the system does not have (a swapped FMU) is None.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .cosim.master import Result
from .cosim.system import Port
from .model import observer, plant
from .model.parameters import (
    NOMINAL_SUFFIX,
    STATE_NAMES,
    BodyWheel,
    Friction,
    body_names,
    from_parameters,
    initial_state,
)
from .scenario import Expectation, Setup
from .wip_system import GROUND_CONTACT

#: |theta_b| below this for good counts as settled [rad]
SETTLED = 1e-3
TRUTH = ("truth.tau_d1", "truth.tau_d2")


def input_series(result: Result, setup: Setup, port: Port) -> np.ndarray:
    """The value an input port gets at each recorded time: its source column, its connection's
    source column, or its start value; with the scenario's input overrides applied."""
    times = result["time"]
    if str(port) in result.columns:
        return result[str(port)]  # a source column, overrides included
    link = next((c.source for c in setup.system.connections if c.target == port), None)
    if link is not None:
        values = result[str(link)].copy()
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


def truth_columns(result: Result, setup: Setup) -> dict[str, np.ndarray]:
    """tau_d = M_hat q'' + N_hat - tau (eq. (7)) of the true plant at each recorded time, with the
    observer's nominal model: what the observer should estimate. Empty unless the plant is WipPlant."""
    models = {name: interface.model_name for name, interface in setup.system.interfaces.items()}
    if models.get("plant") != "WipPlant" or models.get("observer") != "WipObserver":
        return {}
    true = setup.parameters("plant")
    body, friction = from_parameters(BodyWheel, true), from_parameters(Friction, true)
    nominal = from_parameters(BodyWheel, setup.parameters("observer"), body_names(NOMINAL_SUFFIX))
    u = input_series(result, setup, Port("plant", "u"))
    tau_ex = input_series(result, setup, Port("plant", "tau_ex"))
    states = np.column_stack([result[f"plant.{n}"] for n in STATE_NAMES])
    accelerations = plant.bind_accelerations(body, friction)
    tau_d = np.empty((len(states), 2))
    for i, state in enumerate(states):
        alpha = accelerations(state[1], state[2], state[3], u[i] + tau_ex[i])
        tau_d[i] = observer.equivalent_disturbance(nominal, state[1], state[3], alpha, u[i])
    return {TRUTH[0]: tau_d[:, 0], TRUTH[1]: tau_d[:, 1]}


def _column(result: Result, extra: dict[str, np.ndarray], name: str) -> np.ndarray | None:
    if name in extra:
        return extra[name]
    return result[name] if name in result.columns else None


def _max_abs(values: np.ndarray | None, mask: np.ndarray) -> float | None:
    if values is None or not mask.any():
        return None
    return float(np.max(np.abs(values[mask])))


def _entry_time(times: np.ndarray, inside: np.ndarray) -> float | None:
    """The first time from which ``inside`` holds to the end (None if it does not hold at the end)."""
    if len(inside) == 0 or not inside[-1]:
        return None
    outside = np.flatnonzero(~inside)
    return float(times[0] if len(outside) == 0 else times[outside[-1] + 1])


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


def fell(result: Result) -> bool:
    """Whether the run stopped because the body reached the ground: the plant's own output, read
    after it discarded the step (never the text of its log)."""
    return result.status == "discarded" and result.final.get(GROUND_CONTACT) == 1.0


def metrics(result: Result, setup: Setup, extra: dict[str, np.ndarray]) -> dict[str, float | bool | None]:
    """The run's numbers: see the README, "Results"."""
    times = result["time"]
    controller = setup.parameters("controller") if "controller" in setup.system.interfaces else {}
    T_f = float(controller.get("T_f", 0.0) or 0.0)
    phi = controller.get("phi")
    after_tf = times >= setup.settings.start + T_f
    theta_b = _column(result, extra, "plant.theta_b")
    s = _column(result, extra, "controller.s")
    u = _column(result, extra, "controller.u")
    out: dict[str, float | bool | None] = {
        "fell": fell(result),
        "stop_time": result.stop_time,
        "max_abs_theta_b": _max_abs(theta_b, times >= times[0]) if len(times) else None,
        "max_abs_theta_b_after_T_f": _max_abs(theta_b, after_tf),
        "max_abs_theta_b_after_1s": _max_abs(theta_b, times >= setup.settings.start + 1.0),
        "settling_time": None if theta_b is None else _entry_time(times, np.abs(theta_b) < SETTLED),
        "max_abs_u": _max_abs(u, times >= times[0]) if len(times) else None,
        "boundary_layer_time": None if s is None or phi is None else _entry_time(times, np.abs(s) <= float(phi)),
    }
    for i, name in enumerate(TRUTH, start=1):
        estimate, true = _column(result, extra, f"observer.tau_d{i}_hat"), extra.get(name)
        error = None if estimate is None or true is None or not after_tf.any() else estimate - true
        out[f"rms_tau_d{i}_error_after_T_f"] = None if error is None else float(np.sqrt(np.mean(error[after_tf] ** 2)))
    assert tuple(out) == METRICS, "analysis.METRICS must name what metrics() returns"
    return out


@dataclass(frozen=True)
class Verdict:
    expectation: str
    passed: bool
    detail: str


def check(expectation: Expectation, result: Result, extra: dict[str, np.ndarray]) -> Verdict:
    """Whether the run meets ``expectation``; ``detail`` gives the value that decided it."""
    text = str(expectation)
    if result.status == "error":  # a run that went wrong decides nothing
        return Verdict(text, False, f"undecided: status error at t = {result.stop_time:g} s")
    if expectation.falls is not None:
        detail = f"status {result.status} at t = {result.stop_time:g} s"
        # "does not fall" asks for a run that went to its end, not only for no fall
        return Verdict(text, fell(result) if expectation.falls else result.complete, detail)
    times = result["time"]
    values = _column(result, extra, expectation.variable)
    window = np.ones(len(times), dtype=bool)
    if expectation.after is not None:
        window &= times >= expectation.after - 1e-12
    if expectation.before is not None:
        window &= times <= expectation.before + 1e-12
    if expectation.before is not None and times[-1] < expectation.before - 1e-12 or not window.any():
        return Verdict(text, False, f"the run stopped at {result.stop_time:g} s, before the window ends")
    part = values[window]
    failures = []
    if expectation.max_abs is not None and np.max(np.abs(part)) > expectation.max_abs:
        failures.append(f"max |x| = {np.max(np.abs(part)):.4g}")
    if expectation.max is not None and np.max(part) > expectation.max:
        failures.append(f"max = {np.max(part):.4g}")
    if expectation.min is not None and np.min(part) < expectation.min:
        failures.append(f"min = {np.min(part):.4g}")
    if not result.complete and expectation.before is None:
        failures.append(f"the run stopped at {result.stop_time:g} s")
    if failures:
        return Verdict(text, False, "; ".join(failures))
    return Verdict(text, True, f"max |x| = {np.max(np.abs(part)):.4g}, range [{np.min(part):.4g}, {np.max(part):.4g}]")


def verdicts(setup: Setup, result: Result, extra: dict[str, np.ndarray]) -> list[Verdict]:
    """Every expectation of the scenario; with none about falling, "does not fall" is implied."""
    expectations = list(setup.scenario.expectations)
    if not any(e.falls is not None for e in expectations):
        expectations.insert(0, Expectation("(implied)", falls=False))
    return [check(e, result, extra) for e in expectations]


def reference_error(result: Result, setup: Setup) -> float | None:
    """max |theta_b - theta_b of the monolithic continuous-time reference| over the run [rad]: what
    sampling costs. None unless the system is the paper's loop of our plant, observer and controller (one nominal
    model, the exact design: no authors' v(t), no input hold, no events, only tau_ex disturbed)."""
    from .model.controller import TsmcGains
    from .model.observer import ObserverGains
    from .reference import ClosedLoop, simulate_reference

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
        z0=(float(observer_["z1_0"]), float(observer_["z2_0"])),
        theta_b_desired=float(controller_["theta_b_desired"]),
        u_max=float(controller_["u_max"]),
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
