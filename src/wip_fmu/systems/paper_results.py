"""What the paper's loops compute from a run: the true equivalent disturbance the observer should
estimate (eq. (7)) and the monolithic continuous-time reference a run is compared with. Named by
:data:`wip_fmu.systems.paper.MEASURES`; each applies only where the components are the template's
own FMUs (a plant swapped in by ``[fmus]`` has other equations)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from ..cosim.row_store import Rows, Table
from ..cosim.system import Port
from ..cosim.values import Value, numeric
from ..errors import InputError, RunError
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
from .template import own_fmus

if TYPE_CHECKING:
    from ..cosim.result import Result
    from ..scenario.binding import Setup

#: the computed columns: the true tau_d1, tau_d2 [N.m]
TRUTH = ("truth.tau_d1", "truth.tau_d2")


def truth_columns(result: Result, setup: Setup) -> Table:
    """tau_d = M_hat q'' + N_hat - tau (eq. (7)) of the true plant at each recorded time, with the
    observer's nominal model: what the observer should estimate (columns ``TRUTH``), computed a
    chunk of rows at a time. No columns unless the plant and the observer are the template's."""
    from ..results.analysis import input_column, input_series

    if not own_fmus(setup, "plant", "observer"):
        return Table([], [])
    true = setup.parameters("plant")
    body, friction = from_parameters(BodyWheel, true), from_parameters(Friction, true)
    nominal = from_parameters(BodyWheel, setup.parameters("observer"), body_names(NOMINAL_SUFFIX))
    accelerations = plant.bind_accelerations(body, friction)
    recorded = result.table
    inputs = [Port("plant", "u"), Port("plant", "tau_ex")]
    states = [f"plant.{n}" for n in STATE_NAMES[1:]]  # theta_b, omega_w, omega_b
    sources = [input_column(recorded, setup, port) for port in inputs]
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


def reference_error(result: Result, setup: Setup) -> float | None:
    """max |theta_b - theta_b of the monolithic continuous-time reference| over the run [rad]. None
    unless the system is the paper's loop of the template's plant, observer and controller (one
    nominal model, the exact design: no authors' v(t), no input hold, no events, only tau_ex
    disturbed)."""
    from ..model.controller import TsmcGains
    from ..model.observer import ObserverGains
    from ..reference import ClosedLoop, simulate_reference

    if set(setup.system.interfaces) != {"plant", "observer", "controller"}:
        return None
    if not own_fmus(setup, "plant", "observer", "controller"):
        return None
    if setup.events or set(setup.sources) - {"plant.tau_ex"}:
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
    except RunError:
        return None
    return float(np.max(np.abs(result["plant.theta_b"] - reference["theta_b"])))


def _real(values: Mapping[str, Value | None], name: str) -> float:
    """Parameter ``name`` of a component's ``values``, a number."""
    value = values[name]
    if not numeric(value):
        raise InputError(f"parameter {name} is {value!r}, not a number")
    return float(value)
