"""WipPid: the PID baseline, a wheel-rate loop around a body-pitch PID, as a co-simulation FMU."""

from __future__ import annotations

from ..model import pid
from ..model.parameters import PAPER_INITIAL_STATE
from ..model.pid import PidGains, PidState
from .base import WipModel
from .variables import Experiment, Var, finite, nonnegative, output, parameter, positive, real_input

MEASURED = ("theta_b", "omega_w")


class PidModel(WipModel):
    """A sampled PID (``wip_fmu.model.pid``): after a step that ends at t, u is the law at t with
    the inputs last set and the integral and derivative filter advanced over the step; in
    initialization mode, with the initial inputs. The filter starts at the pitch of the first
    step's inputs (the first sample a host gives after initialization), so that no derivative
    kick comes from a start value."""

    # the FMU variables of VARIABLES, as attributes (tests/unit/test_variable_attributes.py)
    theta_b: float
    omega_w: float
    u: float
    u_demand: float
    e: float
    k_p: float
    k_i: float
    k_d: float
    T_d: float
    T_t: float
    k_w: float
    theta_b_desired: float
    u_max: float

    description = (
        "PID baseline of the unicycle pitch: a wheel-rate loop sets the pitch reference, a PID with a "
        "filtered derivative and back-calculation anti-windup gives the motor torque."
    )
    default_experiment = Experiment(start_time=0.0, stop_time=1.0, step_size=1e-3)

    VARIABLES: tuple[Var, ...] = (
        real_input("theta_b", "rad", "Measured body pitch (start: the paper's initial tilt)", PAPER_INITIAL_STATE[1]),
        real_input("omega_w", "rad/s", "Measured wheel angular velocity"),
        output("u", "N.m", "Motor torque, limited to |u| <= u_max", MEASURED),
        output("u_demand", "N.m", "Motor torque before the actuator limit", MEASURED),
        output("e", "rad", "Pitch error theta_b - theta_b_desired + k_w omega_w", MEASURED),
        parameter("k_p", PidGains.k_p, "N.m/rad", "Proportional gain on the pitch error"),
        parameter("k_i", PidGains.k_i, "N.m/(rad.s)", "Integral gain on the pitch error"),
        parameter("k_d", PidGains.k_d, "N.m.s/rad", "Derivative gain on the measured pitch"),
        parameter("T_d", PidGains.T_d, "s", "Time constant of the derivative's first-order filter", positive),
        parameter("T_t", PidGains.T_t, "s", "Tracking time of the anti-windup back-calculation", positive),
        parameter("k_w", PidGains.k_w, "s", "Wheel-rate loop: pitch reference per wheel rate", finite),
        parameter("theta_b_desired", 0.0, "rad", "Desired body pitch", tunable=True),
        parameter("u_max", 0.0, "N.m", "Actuator torque limit |u| <= u_max; 0: no limit", nonnegative, tunable=True),
    )
    STATE = ("integral", "filtered", "started")

    def __init__(self, **kwargs: object) -> None:
        self.integral = self.filtered = 0.0
        self.started = False
        super().__init__(**kwargs)

    def _configure(self) -> str | None:
        self._gains = PidGains(self.k_p, self.k_i, self.k_d, self.T_d, self.T_t, self.k_w)
        return None

    def _start(self) -> None:
        self.started = False

    def _state(self) -> PidState:
        return PidState(self.integral, self.filtered) if self.started else pid.start(self.theta_b)

    def _law(self) -> pid.PidOutput:
        return pid.law(self._gains, self._state(), self.theta_b, self.omega_w, self.theta_b_desired, self.u_max)

    def _advance(self, t: float, h: float) -> str | None:
        out = self._law()
        self.integral, self.filtered = pid.advance(self._gains, self._state(), out, h)
        self.started = True
        return None

    def _update_outputs(self) -> None:
        self.u, self.u_demand, self.e, _ = self._law()
