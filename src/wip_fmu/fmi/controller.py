"""WipController: the terminal sliding mode controller, eq. (16)-(28), as a co-simulation FMU."""

from __future__ import annotations

from ..model import controller, samples
from ..model.controller import TsmcGains
from .base import WipModel
from .nominal import MEASURED_PITCH, NOMINAL_VARIABLES, NominalParameters, nominal_body
from .variables import Experiment, Var, flag, nonnegative, output, parameter, positive, real_input

ALL_INPUTS = ("theta_b", "omega_b", "tau_d1_hat", "tau_d2_hat")
MEASURED = ("theta_b", "omega_b")


class ControllerModel(WipModel, NominalParameters):
    """A sampled controller: after a step that ends at t its outputs are the law evaluated at t
    with the inputs last set; in initialization mode, with the initial inputs.

    The terminal function starts when initialization ends, from e and e' = omega_b then
    (a0, a1 of eq. (20)), and again whenever ``theta_b_desired`` changes (from the error at
    the first output evaluation after the change), so that each new set point is reached in T_f.
    The sample it first plans from is taken for a measurement only if the sample at its next
    step continues it (``samples.continues``): a host that left the inputs at zero or at their
    start values through initialization makes it plan again from that next sample.
    """

    # the FMU variables of VARIABLES, as attributes (tests/unit/test_variable_attributes.py)
    theta_b: float
    omega_b: float
    tau_d1_hat: float
    tau_d2_hat: float
    u: float
    u_demand: float
    s: float
    w: float
    v: float
    e: float
    c_smc: float
    T_f: float
    phi: float
    gamma: float
    d1: float
    d2: float
    theta_b_desired: float
    u_max: float
    authors_v: bool

    description = (
        "Terminal sliding mode controller (eq. (16)-(28)) of the unicycle pitch, fed by the "
        "disturbance observer. Sampled: outputs are the law at the communication point with "
        "the inputs last set."
    )
    default_experiment = Experiment(start_time=0.0, stop_time=1.0, step_size=1e-3)

    VARIABLES: tuple[Var, ...] = (
        *MEASURED_PITCH,
        real_input("tau_d1_hat", "N.m", "Estimated equivalent disturbance, first row"),
        real_input("tau_d2_hat", "N.m", "Estimated equivalent disturbance, second row"),
        output("u", "N.m", "Motor torque, eq. (23), limited to |u| <= u_max", ALL_INPUTS),
        output("u_demand", "N.m", "Motor torque of eq. (23) before the actuator limit", ALL_INPUTS),
        output("s", "rad/s", "Sliding variable, eq. (18)", MEASURED),
        output("w", "rad/s", "Terminal term w = v' + c_smc v, eq. (19)", MEASURED),
        output("v", "rad", "Terminal function, eq. (20)", MEASURED),
        output("e", "rad", "Pitch error theta_b - theta_b_desired", ("theta_b",)),
        *NOMINAL_VARIABLES,
        parameter("c_smc", TsmcGains.c_smc, "1/s", "Sliding surface slope, eq. (18)", positive),
        parameter("T_f", TsmcGains.T_f, "s", "Time to reach the set point, eq. (20)", positive),
        parameter("phi", TsmcGains.phi, "rad/s", "Boundary layer width of sat(s), eq. (25)", positive),
        parameter("gamma", TsmcGains.gamma, "kg2.m4/s2", "Reaching gain, eq. (26)-(28)", positive),
        parameter("d1", TsmcGains.d1, "N.m", "Bound of the first estimate error, eq. (21)", nonnegative),
        parameter("d2", TsmcGains.d2, "N.m", "Bound of the second estimate error, eq. (21)", nonnegative),
        parameter("theta_b_desired", 0.0, "rad", "Desired body pitch", tunable=True),
        parameter("u_max", 0.0, "N.m", "Actuator torque limit |u| <= u_max; 0: no limit", nonnegative, tunable=True),
        flag(
            "authors_v",
            "Reproduce the authors' v(t): a0, a1 from the live state and v', v'' with factors 3/2 "
            "and 3 (MODEL.md, why Figure 8 differs)",
        ),
    )
    STATE = ("plan_time", "plan_e", "plan_de", "planned_desired", "plan_checked")

    def __init__(self, **kwargs: object) -> None:
        self.plan_time = self.plan_e = self.plan_de = self.planned_desired = 0.0
        self.plan_checked = False
        super().__init__(**kwargs)

    def _configure(self) -> str | None:
        try:
            self._nominal = nominal_body(self)
        except ValueError as error:
            return str(error)
        self._gains = TsmcGains(self.c_smc, self.T_f, self.phi, self.gamma, self.d1, self.d2)
        return None

    def _start(self) -> None:
        self._plan()
        self.plan_checked = False

    def _plan(self) -> None:
        self.plan_time = self.time
        self.plan_e = self.theta_b - self.theta_b_desired
        self.plan_de = self.omega_b
        self.planned_desired = self.theta_b_desired

    def _advance(self, t: float, h: float) -> str | None:
        if not self.plan_checked and t > self.plan_time:
            self.plan_checked = True
            theta_b0 = self.plan_e + self.planned_desired
            if not samples.continues(theta_b0, self.plan_de, self.theta_b, self.omega_b, t - self.plan_time):
                self._plan()  # from the samples at t, the first that are the plant's
        return None

    def _update_outputs(self) -> None:
        if not self.initialized or self.theta_b_desired != self.planned_desired:
            self._plan()
        e = self.theta_b - self.theta_b_desired
        if self.authors_v:
            v, dv, ddv = controller.terminal_function(self.time - self.plan_time, e, self.omega_b, self.T_f, True)
        else:
            v, dv, ddv = controller.terminal_function(self.time - self.plan_time, self.plan_e, self.plan_de, self.T_f)
        out = controller.control_law(
            self._nominal,
            self._gains,
            self.theta_b,
            self.omega_b,
            self.tau_d1_hat,
            self.tau_d2_hat,
            e,
            v,
            dv,
            ddv,
            self.u_max,
        )
        self.u, self.u_demand, self.s, self.w, self.v, self.e = out.u, out.u_demand, out.s, out.w, out.v, out.e
