"""WipController alone through fmpy: its outputs are the equations of MODEL.md at given inputs."""

import math

import numpy as np
import pytest

from wip_fmu.cosim.slave import Slave

# MODEL.md's nominal model and gains, written out independently of wip_fmu.model
MB, MW, IB, IW, L, R, G = 100.0, 7.0, 84.6045, 0.1445, 0.7, 0.203, 9.81
C, TF, PHI, GAMMA, D1, D2 = 6.0, 0.5, 0.01, 3.0, 1.0, 6.0
M11, M12, M22, GB = (MB + MW) * R**2 + IW, MB * L * R, MB * L**2 + IB, MB * G * L


def law(t, theta_b, omega_b, tau1, tau2, e0, de0, desired=0.0):
    e = theta_b - desired
    a2, a3 = -3 * e0 / TF**2 - 2 * de0 / TF, 2 * e0 / TF**3 + de0 / TF**2
    if t < TF:  # the terminal phase is [0, T_f)
        v, dv, ddv = e0 + de0 * t + a2 * t**2 + a3 * t**3, de0 + 2 * a2 * t + 3 * a3 * t**2, 2 * a2 + 6 * a3 * t
    else:
        v = dv = ddv = 0.0
    c, s2 = math.cos(theta_b), math.sin(theta_b)
    b, det = M11 + M12 * c, M11 * M22 - (M12 * c) ** 2
    w = dv + C * v
    s = omega_b + C * e - w
    k = GAMMA + M11 * D2 + b * D1
    sat = s / PHI if abs(s) <= PHI else np.sign(s)
    u = (
        M11 * GB * s2
        - M12**2 * omega_b**2 * s2 * c
        + M11 * tau2
        - b * tau1
        + det * (C * omega_b - ddv - C * dv)
        + k * sat
    ) / b
    return {"u": u, "s": s, "w": w, "v": v, "e": e}


OUTPUTS = ["u", "s", "w", "v", "e"]


def test_outputs_match_the_equations(fmus):
    inputs0 = {"theta_b": -0.15, "omega_b": 0.2, "tau_d1_hat": 200.0, "tau_d2_hat": -30.0}
    with Slave(fmus["WipController"], "controller") as slave:
        slave.set(inputs0)
        slave.setup(0.0)
        slave.enter_initialization()
        initial = dict(zip(OUTPUTS, slave.get(OUTPUTS)))
        slave.exit_initialization()
        assert initial == pytest.approx(law(0.0, *inputs0.values(), -0.15, 0.2), rel=1e-12)
        assert initial["s"] == pytest.approx(0.0, abs=1e-15)
        h = 1e-3
        # the first samples continue the one planned from (samples.continues); then anything
        start = [(-0.15 + 0.2 * h, 0.2, 200.0, -30.0), (-0.15 + 0.4 * h, 0.2, 200.0, -30.0)]
        for k, (theta_b, omega_b, tau1, tau2) in enumerate(
            start + [(-0.14, 0.3, 210.0, -25.0), (-0.1, 0.25, 190.0, 10.0)] * 300
        ):
            slave.set({"theta_b": theta_b, "omega_b": omega_b, "tau_d1_hat": tau1, "tau_d2_hat": tau2})
            assert slave.step(k * h, h)
            t = (k + 1) * h
            if k % 97 == 0:
                got = dict(zip(OUTPUTS, slave.get(OUTPUTS)))
                assert got == pytest.approx(law(t, theta_b, omega_b, tau1, tau2, -0.15, 0.2), rel=1e-10, abs=1e-12)


def test_a_first_sample_that_is_no_measurement_is_planned_again_from_the_next(fmus):
    """A host that leaves the inputs at 0 through initialization and sets the plant's samples only
    after the first step: the terminal function starts from the sample at t1, at t1, as it would
    have at t0 from the plant's initial state; while a sample continues the last, nothing changes."""
    h = 1e-3
    with Slave(fmus["WipController"], "controller") as slave:
        slave.initialize(0.0, {"theta_b": 0.0, "omega_b": 0.0})
        assert slave.step(0.0, h)  # the inputs still 0: the plan from (0, 0)
        assert slave.get_one("v") == 0.0
        sample = {"theta_b": -0.1745, "omega_b": 0.01, "tau_d1_hat": 0.0, "tau_d2_hat": 0.0}
        slave.set(sample)
        assert slave.step(h, h)
        got = dict(zip(OUTPUTS, slave.get(OUTPUTS)))
        assert got == pytest.approx(law(h, *sample.values(), -0.1745, 0.01), rel=1e-10, abs=1e-12)
        theta_b = -0.1745 + 0.01 * h  # continues the last: the plan of t1 stays
        slave.set({"theta_b": theta_b})
        assert slave.step(2 * h, h)
        got = dict(zip(OUTPUTS, slave.get(OUTPUTS)))
        assert got == pytest.approx(law(2 * h, theta_b, 0.01, 0.0, 0.0, -0.1745, 0.01), rel=1e-10, abs=1e-12)


def test_actuator_limit_and_set_point_change(fmus):
    with Slave(fmus["WipController"], "controller") as slave:
        slave.initialize(0.0, {"theta_b": -0.1745})
        assert abs(slave.get_one("u")) > 100
        slave.set({"u_max": 100.0})
        assert slave.step(0.0, 1e-3)
        assert slave.get(["u", "u_demand"])[0] == pytest.approx(math.copysign(100.0, slave.get_one("u_demand")))
        slave.set({"u_max": 0.0})
        for k in range(1, 700):
            assert slave.step(k * 1e-3, 1e-3)
        # a new set point re-plans v from the error at the next communication point
        slave.set({"theta_b_desired": 0.05, "theta_b": 0.0})
        assert slave.step(0.7, 1e-3)
        v, e, s = slave.get(["v", "e", "s"])
        assert v == pytest.approx(-0.05) and e == pytest.approx(-0.05) and s == pytest.approx(0.0, abs=1e-15)
