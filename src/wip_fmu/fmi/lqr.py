"""WipLqr: the linear baseline, a state-feedback LQR controller, as a co-simulation FMU."""

from __future__ import annotations

from ..model import lqr
from ..model.parameters import PAPER_INITIAL_STATE
from .base import WipModel
from .variables import Experiment, Var, nonnegative, output, parameter, real_input

STATE = ("theta_w", "theta_b", "omega_w", "omega_b")
#: K for Table 2's nominal model and wip_fmu.lqr_design's default weights (a test recomputes them with scipy)
DEFAULT_GAINS = (-31.62277660168413, -2476.282844869163, -70.64993788035716, -1065.0349326841142)


class LqrModel(WipModel):
    """u = -(k1 theta_w + k2 theta_b + k3 omega_w + k4 omega_b), limited to |u| <= u_max: the LQR
    of the nominal model linearized about upright. The gains are parameters: ``wip_fmu.lqr_design``
    computes them (scipy's Riccati solver) for a scenario's nominal model and weights. Sampled like
    the TSMC controller: after a step that ends at t, u is the law with the inputs last set."""

    # the FMU variables of VARIABLES, as attributes (tests/unit/test_variable_attributes.py)
    theta_w: float
    theta_b: float
    omega_w: float
    omega_b: float
    u: float
    u_demand: float
    k1: float
    k2: float
    k3: float
    k4: float
    u_max: float

    description = (
        "LQR state feedback u = -K x of the unicycle, x = (theta_w, theta_b, omega_w, omega_b), for the "
        "nominal model linearized about upright; the linear baseline the paper argues against."
    )
    default_experiment = Experiment(start_time=0.0, stop_time=1.0, step_size=1e-3)

    VARIABLES: tuple[Var, ...] = (
        real_input("theta_w", "rad", "Measured wheel angle"),
        real_input("theta_b", "rad", "Measured body pitch (start: the paper's initial tilt)", PAPER_INITIAL_STATE[1]),
        real_input("omega_w", "rad/s", "Measured wheel angular velocity"),
        real_input("omega_b", "rad/s", "Measured body pitch rate"),
        output("u", "N.m", "Motor torque -K x, limited to |u| <= u_max", STATE),
        output("u_demand", "N.m", "Motor torque -K x before the actuator limit", STATE),
        parameter("k1", DEFAULT_GAINS[0], "N.m/rad", "Gain on theta_w"),
        parameter("k2", DEFAULT_GAINS[1], "N.m/rad", "Gain on theta_b"),
        parameter("k3", DEFAULT_GAINS[2], "N.m.s/rad", "Gain on omega_w"),
        parameter("k4", DEFAULT_GAINS[3], "N.m.s/rad", "Gain on omega_b"),
        parameter("u_max", 0.0, "N.m", "Actuator torque limit |u| <= u_max; 0: no limit", nonnegative, tunable=True),
    )

    def _advance(self, t: float, h: float) -> str | None:
        return None

    def _update_outputs(self) -> None:
        state = (self.theta_w, self.theta_b, self.omega_w, self.omega_b)
        self.u, self.u_demand = lqr.state_feedback((self.k1, self.k2, self.k3, self.k4), state, self.u_max)
