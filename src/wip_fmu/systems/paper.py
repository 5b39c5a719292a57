"""The paper's closed loops as templates: the TSMC with the NDO (Figure 3), and the LQR and PID
baselines in the controller's place."""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import replace
from typing import TYPE_CHECKING

from ..cosim.system import Connection
from ..cosim.values import Value, numeric
from ..model.parameters import NOMINAL_SUFFIX, STATE_NAMES, body_names
from . import paper_results
from .template import Design, KeyTable, Measures, Template, register

if TYPE_CHECKING:
    from ..scenario.reader import TomlTable
    from ..scenario.specs import Scenario, StartValue

CONNECTIONS = (
    "plant.theta_b -> observer.theta_b",
    "plant.omega_w -> observer.omega_w",
    "plant.omega_b -> observer.omega_b",
    "plant.u_applied -> observer.u",
    "plant.state_time -> observer.sample_time",
    "plant.theta_b -> controller.theta_b",
    "plant.omega_b -> controller.omega_b",
    "observer.tau_d1_hat -> controller.tau_d1_hat",
    "observer.tau_d2_hat -> controller.tau_d2_hat",
    "controller.u -> plant.u",
)
#: instance name -> the FMU file built by ``wip-fmu build`` (``wip_fmu.registry``)
TSMC_FILES = {"plant": "WipPlant.fmu", "observer": "WipObserver.fmu", "controller": "WipController.fmu"}

#: the linear baseline in the controller's place: state feedback from the plant; the observer
#: still runs (its estimates are recorded) but nothing uses them
LQR_CONNECTIONS = (
    *(text for text in CONNECTIONS if Connection.parse(text).target.component == "observer"),
    "plant.theta_w -> controller.theta_w",
    "plant.theta_b -> controller.theta_b",
    "plant.omega_w -> controller.omega_w",
    "plant.omega_b -> controller.omega_b",
    "controller.u -> plant.u",
)

#: the plant's output that says the body reached the ground (WipPlant's; a plant swapped in must
#: have it for a scenario that expects a fall)
GROUND_CONTACT = "plant.ground_contact"


def _upright(key: str, value: float) -> str | None:
    if key == "theta_b" and abs(value) >= math.pi / 2:
        return "the body starts on the ground: need |theta_b| < pi/2 rad"
    return None


#: [initial] theta_b, ...: the plant's initial state (its parameters theta_b_0, ...)
INITIAL = KeyTable("initial", ("plant",), {name: f"{name}_0" for name in STATE_NAMES}, _upright)
#: [nominal] m_b, ...: the nominal model of the observer and the controller (m_b_hat, ...)
NOMINAL = KeyTable("nominal", ("observer", "controller"), body_names(NOMINAL_SUFFIX))


def gravity_torque(plant: Mapping[str, Value | None]) -> float:
    """The plant's m_b g l [N.m]: the unit of a sine disturbance's ``gravity_fraction``."""
    m_b, g, l = plant["m_b"], plant["g"], plant["l"]
    if not (numeric(m_b) and numeric(g) and numeric(l)):
        raise KeyError("m_b, g and l")
    return float(m_b) * float(g) * float(l)


#: what the metrics and figures read of the paper's loop
MEASURES = Measures(
    angle="plant.theta_b",
    torque="controller.u",
    design_time="controller.T_f",
    sliding=("controller.s", "controller.phi"),
    estimates=tuple(zip(("observer.tau_d1_hat", "observer.tau_d2_hat"), paper_results.TRUTH)),
    truth=paper_results.truth_columns,
    reference_error=paper_results.reference_error,
    body="plant",
)

#: a baseline in the controller's place: no design time, no sliding variable; the reference is the TSMC loop's
BASELINE_MEASURES = replace(MEASURES, design_time=None, sliding=None, reference_error=None)

PAPER = register(
    Template(
        name="tsmc",
        description="the paper's loop: plant, NDO observer, TSMC controller (Figure 3)",
        fmus=TSMC_FILES,
        connections=CONNECTIONS,
        key_tables=(INITIAL, NOMINAL),
        disturbed="plant.tau_ex",
        gravity=("plant", gravity_torque),
        ground_contact=GROUND_CONTACT,
        measures=MEASURES,
    )
)


def lqr_weights(table: TomlTable) -> tuple[tuple[float, ...], float]:
    """[lqr] q (the diagonal of Q: theta_w, theta_b, omega_w, omega_b) and r, checked."""
    from ..lqr_design import Q_DEFAULT, R_DEFAULT

    q = table.raw("q", list(Q_DEFAULT))
    if not (isinstance(q, list) and len(q) == 4 and all(numeric(v) and v >= 0 for v in q)):
        raise table.error("q", "must be four numbers >= 0: the weights of theta_w, theta_b, omega_w, omega_b")
    r = table.number("r", R_DEFAULT, minimum=0.0, above=True)
    table.done()
    return tuple(float(v) for v in q), r


def lqr_start_values(scenario: Scenario, given: list[StartValue]) -> list[StartValue]:
    """[nominal] goes to the observer and to the gains (scipy's Riccati solver,
    ``wip_fmu.lqr_design``), which become the controller's k1..k4 unless [controller] gives them."""
    import numpy as np

    from ..lqr_design import Q_DEFAULT, R_DEFAULT, gains
    from ..model.parameters import NOMINAL_BODY
    from ..scenario.reader import ScenarioError
    from ..scenario.specs import StartValue

    nominal = {s.variable: s.value for s in given if s.component == "controller" and s.key.startswith("nominal.")}
    kept = [s for s in given if not (s.component == "controller" and s.key.startswith("nominal."))]
    fields = {name: field for field, name in body_names(NOMINAL_SUFFIX).items()}
    body = replace(NOMINAL_BODY, **{fields[name]: float(v) for name, v in nominal.items()})
    q, r = scenario.design or (Q_DEFAULT, R_DEFAULT)
    try:
        with warnings.catch_warnings():  # scipy's warnings on an ill-posed design: the one line below says it
            warnings.simplefilter("ignore")
            k = gains(body, q, r)
    except (ValueError, np.linalg.LinAlgError) as error:
        raise ScenarioError(f"{scenario.path}: lqr: no LQR for these weights: {error}") from None
    explicit = {s.variable for s in kept if s.component == "controller"}
    for i, value in enumerate(k, start=1):
        if f"k{i}" not in explicit:
            kept.append(StartValue("controller", f"k{i}", value, f"lqr (k{i} from the Riccati equation)"))
    return kept


LQR = register(
    replace(
        PAPER,
        name="lqr",
        description="the LQR baseline in the controller's place (the observer still runs, unused)",
        fmus={**TSMC_FILES, "controller": "WipLqr.fmu"},
        connections=LQR_CONNECTIONS,
        design=Design("lqr", lqr_weights, lqr_start_values),
        measures=BASELINE_MEASURES,
    )
)


#: the PID baseline in the controller's place: the pitch and the wheel rate from the plant; the
#: observer still runs (its estimates are recorded) but nothing uses them
PID_CONNECTIONS = (
    *(text for text in CONNECTIONS if Connection.parse(text).target.component == "observer"),
    "plant.theta_b -> controller.theta_b",
    "plant.omega_w -> controller.omega_w",
    "controller.u -> plant.u",
)

PID = register(
    replace(
        PAPER,
        name="pid",
        description="the PID baseline in the controller's place (the observer still runs, unused)",
        fmus={**TSMC_FILES, "controller": "WipPid.fmu"},
        connections=PID_CONNECTIONS,
        # [nominal] is the observer's alone: the PID has no model
        key_tables=(INITIAL, replace(NOMINAL, components=("observer",))),
        measures=BASELINE_MEASURES,
    )
)
