"""WipPlant: the wheeled inverted pendulum, eq. (1)-(3), as a co-simulation FMU."""

from __future__ import annotations

import math

from ..model import plant
from ..model.integrator import integrate, rk4_step_mechanical, substep_count
from ..model.parameters import PAPER_INITIAL_STATE, TRUE_BODY, TRUE_FRICTION, BodyWheel, Friction
from .base import WipModel
from .variables import Experiment, Var, local, nonnegative, output, parameter, positive, real_input

FEEDTHROUGH = ("u", "tau_ex")


class PlantModel(WipModel):
    """Inputs are held over each step; RK4 substeps of at most ``max_step`` integrate it. After a
    step, ``u_applied`` is the torque that acted over it and ``state_time`` the time at its end:
    what an observer of the plant needs with the state, whatever order a host calls the FMUs in."""

    # the FMU variables of VARIABLES, as attributes (tests/unit/test_variable_attributes.py)
    u: float
    tau_ex: float
    theta_w: float
    theta_b: float
    omega_w: float
    omega_b: float
    alpha_w: float
    alpha_b: float
    u_applied: float
    state_time: float
    ground_contact: float
    energy: float
    m_b: float
    m_w: float
    I_b: float
    I_w: float
    l: float
    r: float
    D_b: float
    D_w: float
    g: float
    theta_w_0: float
    theta_b_0: float
    omega_w_0: float
    omega_b_0: float
    max_step: float
    ground_margin: float

    description = (
        "Wheeled inverted pendulum (rider on a unicycle), eq. (1)-(3) of the TSMC+NDO paper. "
        "Inputs held over each communication step; fixed-step RK4 with substeps of at most "
        "max_step. Discards the step at which |theta_b| reaches pi/2 (the body on the ground)."
    )
    # tolerance: for a host that integrates the FMI 3.0 plant itself (Model Exchange)
    default_experiment = Experiment(start_time=0.0, stop_time=0.8, step_size=1e-3, tolerance=1e-8)

    VARIABLES: tuple[Var, ...] = (
        real_input("u", "N.m", "Motor torque between body and wheel"),
        real_input("tau_ex", "N.m", "External disturbance torque, first row of eq. (1)"),
        output("theta_w", "rad", "Wheel rotation angle (wheel centre at x = r theta_w)", (), ("theta_w_0",)),
        output("theta_b", "rad", "Body pitch from the upright", (), ("theta_b_0",)),
        output("omega_w", "rad/s", "Wheel angular velocity", (), ("omega_w_0",), "theta_w"),
        output("omega_b", "rad/s", "Body pitch rate", (), ("omega_b_0",), "theta_b"),
        output(
            "alpha_w", "rad/s2", "Wheel angular acceleration with the inputs last set", FEEDTHROUGH, None, "omega_w"
        ),
        output("alpha_b", "rad/s2", "Body pitch acceleration with the inputs last set", FEEDTHROUGH, None, "omega_b"),
        output("u_applied", "N.m", "Motor torque that acted over the last step (0 before the first)", (), ()),
        output("state_time", "s", "The time of the outputs: the end of the last step (the start time before)", (), ()),
        output(
            "ground_contact",
            "1",
            "1 once the body has reached the ground (|theta_b| = pi/2; the step that reached it is discarded), else 0",
            (),
            (),
        ),
        output(
            "energy",
            "J",
            "Kinetic plus potential energy (constant without friction and torques)",
            (),
            ("theta_b_0", "omega_w_0", "omega_b_0", "m_b", "m_w", "I_b", "I_w", "l", "r", "g"),
        ),
        parameter("m_b", TRUE_BODY.m_b, "kg", "Body (rider and frame) mass", positive),
        parameter("m_w", TRUE_BODY.m_w, "kg", "Wheel mass", positive),
        parameter("I_b", TRUE_BODY.I_b, "kg.m2", "Body moment of inertia about its centre of gravity", positive),
        parameter("I_w", TRUE_BODY.I_w, "kg.m2", "Wheel moment of inertia", positive),
        parameter("l", TRUE_BODY.l, "m", "Axle to body centre of gravity distance", positive),
        parameter("r", TRUE_BODY.r, "m", "Wheel radius", positive),
        parameter("D_b", TRUE_FRICTION.D_b, "N.m.s/rad", "Viscous friction in the drive (body-wheel)", nonnegative),
        parameter("D_w", TRUE_FRICTION.D_w, "N.m.s/rad", "Viscous friction at the ground", nonnegative),
        parameter("g", TRUE_BODY.g, "m/s2", "Gravitational acceleration", positive),
        parameter("theta_w_0", PAPER_INITIAL_STATE[0], "rad", "Initial wheel angle"),
        parameter("theta_b_0", PAPER_INITIAL_STATE[1], "rad", "Initial body pitch (the paper's -10 deg)"),
        parameter("omega_w_0", PAPER_INITIAL_STATE[2], "rad/s", "Initial wheel angular velocity"),
        parameter("omega_b_0", PAPER_INITIAL_STATE[3], "rad/s", "Initial body pitch rate"),
        parameter(
            "max_step",
            1e-3,
            "s",
            "Largest internal RK4 substep: the integration accuracy (global error ~ max_step^4)",
            positive,
        ),
        local(
            "ground_margin",
            "rad",
            "pi/2 - |theta_b|: how far the body is from the ground (0 on it; the fall's event indicator)",
            event_indicator=True,
        ),
    )
    DERIVED = frozenset(("alpha_w", "alpha_b", "energy", "ground_margin"))
    CONTINUOUS_STATES = ("theta_w", "theta_b", "omega_w", "omega_b")

    def _configure(self) -> str | None:
        self._body = BodyWheel(self.m_b, self.m_w, self.I_b, self.I_w, self.l, self.r, self.g)
        self._friction = Friction(self.D_b, self.D_w)
        self._accelerations = plant.bind_accelerations(self._body, self._friction)
        if abs(self.theta_b_0) >= 0.5 * math.pi:
            return f"theta_b_0 = {self.theta_b_0!r} rad: the body starts on the ground (|theta_b| >= pi/2)"
        if not self.initialized:
            self.theta_w, self.theta_b = self.theta_w_0, self.theta_b_0
            self.omega_w, self.omega_b = self.omega_w_0, self.omega_b_0
        return None

    def _advance(self, t: float, h: float) -> str | None:
        if self.ground_contact:
            return "the body is on the ground"
        accelerations, drive = self._accelerations, self.u + self.tau_ex  # inputs held over the step

        def accel(theta_b: float, omega_w: float, omega_b: float) -> tuple[float, float]:
            return accelerations(theta_b, omega_w, omega_b, drive)

        state: tuple[float, ...] = (self.theta_w, self.theta_b, self.omega_w, self.omega_b)
        t_end, state, fell = integrate(accel, t, state, h, self.max_step, _on_ground, rk4_step_mechanical)
        if not all(map(math.isfinite, state)):
            return f"the state is not finite after the step: {state}"
        if fell:
            # keep the last state above ground; report where the crossing lies
            self.ground_contact = 1.0
            substep = h / substep_count(h, self.max_step)
            return (
                f"the body reached the ground (|theta_b| = pi/2) between t = {t_end - substep:.9g} s and {t_end:.9g} s"
            )
        self.theta_w, self.theta_b, self.omega_w, self.omega_b = state
        self.u_applied = self.u
        return None

    def _update_outputs(self) -> None:
        self.state_time = self.time  # the state variables are the other outputs

    def _alphas(self) -> tuple[float, float]:
        """The wheel's and the body's angular accelerations [rad/s2], eq. (1)-(3), with the inputs last set."""
        return self._accelerations(self.theta_b, self.omega_w, self.omega_b, self.u + self.tau_ex)

    def _derivatives(self) -> list[float]:
        """d/dt (theta_w, theta_b, omega_w, omega_b)."""
        return [self.omega_w, self.omega_b, *self._alphas()]

    def _update_derived(self) -> None:
        self.alpha_w, self.alpha_b = self._alphas()
        self.energy = plant.mechanical_energy(self._body, (self.theta_w, self.theta_b, self.omega_w, self.omega_b))
        self.ground_margin = 0.5 * math.pi - abs(self.theta_b)

    def _event(self) -> str | None:
        if _on_ground((self.theta_w, self.theta_b)):
            self.ground_contact = 1.0
            return f"the body reached the ground (|theta_b| = pi/2) at t = {self.time:.9g} s"
        return None


def _on_ground(state: tuple[float, ...]) -> bool:
    return abs(state[1]) >= 0.5 * math.pi
