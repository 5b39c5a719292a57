"""WipObserver alone through fmpy: convergence at the rate the eigenvalues of X M_hat^-1 give."""

import math

import numpy as np
import pytest
from scipy.linalg import expm

from wip_fmu.cosim.slave import Slave
from wip_fmu.model import observer
from wip_fmu.model.parameters import NOMINAL_BODY

GAINS = ((2000.0, 0.0), (0.0, 2000.0))


def test_estimate_converges_to_a_constant_disturbance(fmus):
    theta_b, u = 0.1, 5.0
    # held pose, no motion: tau_d = N_hat - tau, eq. (7)
    tau_d = np.array([-u, -NOMINAL_BODY.G_b * math.sin(theta_b)])
    l_matrix = np.array(observer.error_matrix(NOMINAL_BODY, GAINS, theta_b))
    slowest = min(np.linalg.eigvals(l_matrix).real)
    with Slave(fmus["WipObserver"], "observer") as slave:
        slave.initialize(0.0, {"theta_b": theta_b, "omega_w": 0.0, "omega_b": 0.0, "u": u})
        h, errors = 1e-3, {}
        for k in range(1, 401):
            assert slave.step((k - 1) * h, h)
            # the samples at t = k h (the same pose): set before the outputs at t are read
            slave.set({"theta_b": theta_b, "omega_w": 0.0, "omega_b": 0.0})
            if k % 40 == 0:
                t = k * h
                expected = (np.eye(2) - expm(-l_matrix * t)) @ tau_d
                got = np.array(slave.get(["tau_d1_hat", "tau_d2_hat"]))
                assert got == pytest.approx(expected, rel=1e-6, abs=1e-6)
                errors[k] = np.linalg.norm(tau_d - got)
    # once the fast mode has gone, the error decays at the slowest eigenvalue
    assert errors[400] / errors[200] == pytest.approx(math.exp(-slowest * 0.2), rel=1e-3)


def test_rates_enter_the_estimate_directly(fmus):
    with Slave(fmus["WipObserver"], "observer") as slave:
        slave.initialize(0.0, {"theta_b": 0.0, "omega_w": 0.5, "omega_b": -0.25, "c2": 100.0})
        assert slave.get(["tau_d1_hat", "tau_d2_hat"]) == pytest.approx([2000 * 0.5 - 100 * 0.25, -2000 * 0.25])


def test_outputs_read_before_the_samples_are_set_extrapolate_the_estimate(fmus):
    """A Jacobi host reads at t before it sets the samples at t: it gets the estimate at t - h
    extrapolated linearly from t - 2h, and the next doStep still integrates on the true samples."""
    with Slave(fmus["WipObserver"], "jacobi") as jacobi, Slave(fmus["WipObserver"], "ordered") as ordered:
        h, estimates = 1e-3, []
        samples = lambda t: {  # noqa: E731
            "theta_b": 0.1 * math.sin(5 * t),
            "omega_w": math.cos(3 * t),
            "omega_b": 0.5 * math.cos(5 * t),
        }
        for slave in (jacobi, ordered):
            slave.initialize(0.0, {**samples(0.0), "u": 3.0})
        for k in range(1, 6):
            t = k * h
            jacobi.step(t - h, h), ordered.step(t - h, h)
            early = jacobi.get(["tau_d1_hat", "tau_d2_hat"])
            jacobi.set(samples(t)), ordered.set(samples(t))
            estimates.append(ordered.get(["tau_d1_hat", "tau_d2_hat"]))
            if k >= 3:
                prediction = [2 * a - b for a, b in zip(estimates[-2], estimates[-3])]
                assert early == pytest.approx(prediction, rel=1e-12)
            assert jacobi.get(["tau_d1_hat", "tau_d2_hat"]) == pytest.approx(estimates[-1], rel=1e-12)
