"""WipObserver: the nonlinear disturbance observer, eq. (4)-(16), as a co-simulation FMU."""

from __future__ import annotations

import math

from pythonfmu import DefaultExperiment

from ..model import observer
from ..model.integrator import integrate, rk4_step_2
from .base import Var, WipSlave, flag, local, output, parameter, positive, real_input
from .nominal import MEASURED_PITCH, NOMINAL_VARIABLES, nominal_body

RATES = ("omega_w", "omega_b")


class WipObserver(WipSlave):
    """Over a step from t to t + h the measured theta_b, omega_w, omega_b are interpolated
    linearly from the previous sample to the sample last set (taken at t + h, as a
    Gauss-Seidel master sets them after the plant's step), and u is held (the torque the
    plant saw). The X q' term of eq. (14) needs those rates between samples."""

    description = (
        "Nonlinear disturbance observer of the equivalent disturbance tau_d (eq. (4)-(16)). "
        "Measured inputs interpolated between the previous and the last sample, u held; "
        "fixed-step RK4 with substeps of at most max_step."
    )
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=0.5, step_size=1e-3)

    VARIABLES: tuple[Var, ...] = (
        MEASURED_PITCH[0],
        real_input("omega_w", "rad/s", "Measured wheel angular velocity"),
        MEASURED_PITCH[1],
        real_input("u", "N.m", "Motor torque applied to the plant"),
        output("tau_d1_hat", "N.m", "Estimated equivalent disturbance, first row (eq. (15))", RATES),
        output("tau_d2_hat", "N.m", "Estimated equivalent disturbance, second row (eq. (15))", RATES),
        local("z1", "N.m", "Observer state z1 (eq. (12))"),
        local("z2", "N.m", "Observer state z2 (eq. (12))"),
        *NOMINAL_VARIABLES,
        parameter("c1", 2000.0, "N.m.s/rad", "Observer gain X[1,1]"),
        parameter("c2", 0.0, "N.m.s/rad", "Observer gain X[1,2]"),
        parameter("c3", 0.0, "N.m.s/rad", "Observer gain X[2,1]"),
        parameter("c4", 2000.0, "N.m.s/rad", "Observer gain X[2,2]"),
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
            "Hold the measured inputs at the sample last set over each step instead of interpolating "
            "from the previous one (a zero-order hold; for comparison: the X q' term then misses the "
            "rates between samples)",
        ),
    )
    STATE = ("theta_b_prev", "omega_w_prev", "omega_b_prev")

    def __init__(self, **kwargs: object) -> None:
        self.theta_b_prev = self.omega_w_prev = self.omega_b_prev = 0.0
        super().__init__(**kwargs)

    def _configure(self) -> str | None:
        try:
            self._nominal = nominal_body(self)
        except ValueError as error:
            return str(error)
        self._gains = ((self.c1, self.c2), (self.c3, self.c4))
        self._rate = observer.z_rate(self._nominal, self._gains)
        if observer.gain_det(self._gains) == 0.0:
            return f"the gain matrix X = [[c1, c2], [c3, c4]] = {list(map(list, self._gains))} is singular"
        if not self.initialized:
            self.z1, self.z2 = self.z1_0, self.z2_0
        return None

    def _start(self) -> None:
        self.theta_b_prev, self.omega_w_prev, self.omega_b_prev = self.theta_b, self.omega_w, self.omega_b

    def _advance(self, t: float, h: float) -> str | None:
        rate, u = self._rate, self.u
        if self.hold_inputs:
            theta_b0, omega_w0, omega_b0 = self.theta_b, self.omega_w, self.omega_b
        else:
            theta_b0, omega_w0, omega_b0 = self.theta_b_prev, self.omega_w_prev, self.omega_b_prev
        d_theta_b = (self.theta_b - theta_b0) / h
        d_omega_w = (self.omega_w - omega_w0) / h
        d_omega_b = (self.omega_b - omega_b0) / h

        def f(tau: float, z1: float, z2: float) -> tuple[float, float]:
            dt = tau - t
            return rate(z1, z2, theta_b0 + d_theta_b * dt, omega_w0 + d_omega_w * dt, omega_b0 + d_omega_b * dt, u)

        _, z, _ = integrate(f, t, (self.z1, self.z2), h, self.max_step, step=rk4_step_2)
        if not all(map(math.isfinite, z)):
            return f"the observer state is not finite after the step: z = {z}"
        self.z1, self.z2 = z
        self.theta_b_prev, self.omega_w_prev, self.omega_b_prev = self.theta_b, self.omega_w, self.omega_b
        return None

    def _update_outputs(self) -> None:
        z = (self.z1, self.z2)
        self.tau_d1_hat, self.tau_d2_hat = observer.estimate(self._gains, z, self.omega_w, self.omega_b)
