"""WipObserver: the nonlinear disturbance observer, eq. (4)-(16), as a co-simulation FMU."""

from __future__ import annotations

import math

from ..model import observer, samples
from ..model.integrator import integrate, rk4_step_2
from ..model.observer import ObserverGains
from .base import WipModel
from .nominal import MEASURED_PITCH, NOMINAL_VARIABLES, NominalParameters, nominal_body
from .variables import Experiment, Var, flag, local, output, parameter, positive, real_input

#: the inputs of one sample of the plant: the estimates at a communication point integrate up to them
SAMPLE = ("theta_b", "omega_w", "omega_b", "u", "sample_time")


class ObserverModel(WipModel, NominalParameters):
    """The observer integrates eq. (12) from one sample of the plant to the next: the measured
    theta_b, omega_w, omega_b linear between them (the X q' term of eq. (14) needs the rates
    between samples), and u the torque that acted between them, which comes with the later
    sample (the plant's ``u_applied``), over the plant's time between them (its ``state_time``,
    connected to ``sample_time``: a host that steps the FMUs in an order of its own may hand on
    the same plant sample twice, or skip one). Inputs set before ``doStep(t, h)`` are the sample at t;
    the outputs at t + h integrate up to the inputs then set, so they depend on them (declared
    as direct feedthrough); read before those are set, they are the estimate at t extrapolated
    from the one before. A sample and the torque that led to it come from the same plant step
    whatever order a host steps the FMUs in, so any order costs at most a one-step delay.

    The first sample is taken for a measurement only if the next one continues it
    (``samples.continues``): a host that left the inputs at zero or at their start values
    through initialization makes the observer start from its next sample instead."""

    # the FMU variables of VARIABLES, as attributes (tests/unit/test_variable_attributes.py)
    theta_b: float
    omega_w: float
    omega_b: float
    u: float
    sample_time: float
    tau_d1_hat: float
    tau_d2_hat: float
    z1: float
    z2: float
    c1: float
    c2: float
    c3: float
    c4: float
    z1_0: float
    z2_0: float
    max_step: float
    hold_inputs: bool

    description = (
        "Nonlinear disturbance observer of the equivalent disturbance tau_d (eq. (4)-(16)). "
        "Measured inputs interpolated linearly between the samples at the start and the end of "
        "each step (the outputs at t depend on the inputs at t), u held; fixed-step RK4 with "
        "substeps of at most max_step."
    )
    default_experiment = Experiment(start_time=0.0, stop_time=0.5, step_size=1e-3)

    VARIABLES: tuple[Var, ...] = (
        MEASURED_PITCH[0],
        real_input("omega_w", "rad/s", "Measured wheel angular velocity"),
        MEASURED_PITCH[1],
        real_input("u", "N.m", "Motor torque that acted on the plant up to this sample (the plant's u_applied)"),
        real_input(
            "sample_time",
            "s",
            "When the plant was at the measured sample (the plant's state_time); negative, as it starts: "
            "not connected, the observer's own communication points are the sample times",
            -1.0,
        ),
        output("tau_d1_hat", "N.m", "Estimated equivalent disturbance, first row (eq. (15))", SAMPLE),
        output("tau_d2_hat", "N.m", "Estimated equivalent disturbance, second row (eq. (15))", SAMPLE),
        local("z1", "N.m", "Observer state z1 (eq. (12))"),
        local("z2", "N.m", "Observer state z2 (eq. (12))"),
        *NOMINAL_VARIABLES,
        parameter("c1", ObserverGains.c1, "N.m.s/rad", "Observer gain X[1,1]"),
        parameter("c2", ObserverGains.c2, "N.m.s/rad", "Observer gain X[1,2]"),
        parameter("c3", ObserverGains.c3, "N.m.s/rad", "Observer gain X[2,1]"),
        parameter("c4", ObserverGains.c4, "N.m.s/rad", "Observer gain X[2,2]"),
        parameter("z1_0", 0.0, "N.m", "Initial observer state z1"),
        parameter("z2_0", 0.0, "N.m", "Initial observer state z2"),
        parameter(
            "max_step",
            2.5e-4,
            "s",
            "Largest internal RK4 substep: the integration accuracy (the error dynamics run "
            "at the eigenvalues of X M_hat^-1, about 737 and 13 rad/s with the defaults)",
            positive,
        ),
        flag(
            "hold_inputs",
            "Hold the measured inputs at their samples at the start of each step instead of "
            "interpolating to the samples at its end (a zero-order hold; for comparison: the X q' term "
            "then misses the rates between samples)",
        ),
    )
    #: the step under way: z, the inputs and the estimate at its start, its length (0: none),
    #: whether a measured input was set since it began (its end samples are known), the estimate
    #: one step earlier (0: none), and whether the first sample has been found a measurement
    STATE = (
        *("z1_from", "z2_from", "theta_b_from", "omega_w_from", "omega_b_from", "sample_time_from", "h_from"),
        "end_set",
        *("tau_d1_from", "tau_d2_from", "tau_d1_before", "tau_d2_before", "h_before", "measuring"),
    )

    def __init__(self, **kwargs: object) -> None:
        self.z1_from = self.z2_from = self.h_from = self.h_before = 0.0
        self.theta_b_from = self.omega_w_from = self.omega_b_from = self.sample_time_from = 0.0
        self.tau_d1_from = self.tau_d2_from = self.tau_d1_before = self.tau_d2_before = 0.0
        self.end_set = self._z_fresh = self.measuring = False
        super().__init__(**kwargs)
        self._measured = frozenset(vr for vr, name in self._inputs.items() if name in SAMPLE)

    def _inputs_set(self, vrs: list[int]) -> None:
        if not self._measured.isdisjoint(vrs):
            self.end_set = True
            self._z_fresh = False  # z at the end of the step under way needs these samples

    def _configure(self) -> str | None:
        try:
            self._nominal = nominal_body(self)
        except ValueError as error:
            return str(error)
        self._gains = ObserverGains(self.c1, self.c2, self.c3, self.c4).matrix
        self._rate = observer.bind_z_rate(self._nominal, self._gains)
        if observer.gain_det(self._gains) == 0.0:
            return f"the gain matrix X = [[c1, c2], [c3, c4]] = {list(map(list, self._gains))} is singular"
        self._z_fresh = False
        if not self.initialized:
            self.z1 = self.z1_from = self.z1_0
            self.z2 = self.z2_from = self.z2_0
        return None

    def _start(self) -> None:
        self.h_from = self.h_before = 0.0
        self.measuring = False

    def _span(self) -> float:
        """The plant's time from the sample the step under way started from to the one present now
        [s]: by the samples' times when they are connected, else the observer's own step."""
        if self.sample_time >= 0.0 and self.sample_time_from >= 0.0:
            span = self.sample_time - self.sample_time_from
            span = span if span > 0.0 else 0.0  # max(0.0, span) without a call, twice per step
            # one step of the observer's own, but for the rounding of the times' difference
            if abs(span - self.h_from) > 1e-9 * (self.sample_time if self.sample_time > 1.0 else 1.0):
                return span
        return self.h_from

    def _restarts(self) -> bool:
        """Whether the sample present now shows that the first one was no measurement."""
        return (
            not self.measuring
            and self.h_from > 0.0
            and not samples.continues(self.theta_b_from, self.omega_b_from, self.theta_b, self.omega_b, self._span())
        )

    def _advance(self, t: float, h: float) -> str | None:
        # span: the plant's time over the step that ends now, which the slope of the estimate is
        # taken over when it is extrapolated (0: the same plant sample, or none: held)
        span = self._span() if self.h_from > 0.0 else 0.0
        if self._restarts():  # start again from the sample present now, from z_0
            self.h_from = span = 0.0
            self.z1_from, self.z2_from = self.z1_0, self.z2_0
        elif span > 0.0:
            self.measuring = True
        self.tau_d1_before, self.tau_d2_before, self.h_before = self.tau_d1_from, self.tau_d2_from, span
        if self.h_from > 0.0 and self.end_set and self._z_fresh:
            # the outputs were just evaluated on the samples present now: z and the estimate at t
            self.tau_d1_from, self.tau_d2_from = self.tau_d1_hat, self.tau_d2_hat
        else:
            # the step under way ends on the inputs present now
            if self.h_from > 0.0:
                self.z1, self.z2 = self._integrate(self.theta_b, self.omega_w, self.omega_b)
            else:
                self.z1, self.z2 = self.z1_from, self.z2_from
            z = (self.z1, self.z2)
            self.tau_d1_from, self.tau_d2_from = observer.estimate(self._gains, z, self.omega_w, self.omega_b)
        if not all(map(math.isfinite, (self.z1, self.z2))):
            return f"the observer state is not finite: z = {(self.z1, self.z2)}"
        self.z1_from, self.z2_from = self.z1, self.z2
        self.theta_b_from, self.omega_w_from, self.omega_b_from = self.theta_b, self.omega_w, self.omega_b
        self.sample_time_from = self.sample_time
        self.h_from, self.end_set, self._z_fresh = h, False, False
        return None

    def _integrate(self, theta_b1: float, omega_w1: float, omega_b1: float) -> tuple[float, float]:
        """z at the end of the step under way, the measured inputs linear from its start to these
        (held at the start with ``hold_inputs``), u the torque that acted over it."""
        rate, u, h = self._rate, self.u, self._span()
        if h <= 0.0:  # the same plant sample again: no time has passed
            return self.z1_from, self.z2_from
        theta_b0, omega_w0, omega_b0 = self.theta_b_from, self.omega_w_from, self.omega_b_from
        d_theta_b, d_omega_w, d_omega_b = (
            (0.0, 0.0, 0.0)
            if self.hold_inputs
            else ((theta_b1 - theta_b0) / h, (omega_w1 - omega_w0) / h, (omega_b1 - omega_b0) / h)
        )

        def f(dt: float, z1: float, z2: float) -> tuple[float, float]:  # dt: time into the step [s]
            return rate(z1, z2, theta_b0 + d_theta_b * dt, omega_w0 + d_omega_w * dt, omega_b0 + d_omega_b * dt, u)

        _, (z1, z2), _ = integrate(f, 0.0, (self.z1_from, self.z2_from), h, self.max_step, step=rk4_step_2)
        return z1, z2

    def _update_outputs(self) -> None:
        if self.h_from > 0.0 and not self.end_set:
            # read before the samples at the end of the step are set (a Jacobi host reads, then
            # sets): the estimate at the start of the step, extrapolated from the one before
            # (held after the first step); z stays the one at the start of the step
            self.z1, self.z2 = self.z1_from, self.z2_from
            self.tau_d1_hat, self.tau_d2_hat = self.tau_d1_from, self.tau_d2_from
            if self.h_before > 0.0:
                ratio = self.h_from / self.h_before
                self.tau_d1_hat += ratio * (self.tau_d1_from - self.tau_d1_before)
                self.tau_d2_hat += ratio * (self.tau_d2_from - self.tau_d2_before)
            return
        if self.h_from > 0.0 and not self._restarts():
            if not self._z_fresh:
                self.z1, self.z2 = self._integrate(self.theta_b, self.omega_w, self.omega_b)
                self._z_fresh = True
        else:
            self.z1, self.z2 = self.z1_from, self.z2_from
        self.tau_d1_hat, self.tau_d2_hat = observer.estimate(
            self._gains, (self.z1, self.z2), self.omega_w, self.omega_b
        )
