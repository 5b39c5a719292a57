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


def _sample(k: int, h: float) -> dict[str, float]:
    """A made-up motion of the plant at t = k h, with the torque that acted up to it."""
    t = k * h
    return {
        "theta_b": -0.17 + 0.1 * math.sin(3.0 * t),
        "omega_w": 2.0 * math.cos(t),
        "omega_b": 0.3 * math.cos(3.0 * t),
        "u": 40.0 * math.sin(5.0 * t),
        "sample_time": t,
    }


def test_the_same_plant_sample_twice_costs_nothing(fmus):
    """A host that steps the observer before the plant at one step and after it at the next hands
    it the plant's sample twice, then skips one: over the plant's time (sample_time) the estimates
    are those of an observer that got each sample once, at steps of 2 h."""
    h = 1e-3
    with Slave(fmus["WipObserver"], "twice") as twice, Slave(fmus["WipObserver"], "once") as once:
        twice.initialize(0.0, _sample(0, h))
        once.initialize(0.0, _sample(0, h))
        for k in range(200):
            if k % 2 == 0:
                assert once.step(k * h, 2 * h)
                once.set(_sample(k + 2, h))
            assert twice.step(k * h, h)
            twice.set(_sample(k + 1 if k % 2 else k, h))  # 0, 2, 2, 4, 4, ...: each plant sample twice
            if k % 2 == 1:  # the same up to the rounding of the samples' times' differences
                expected = once.get(["tau_d1_hat", "tau_d2_hat"])
                assert twice.get(["tau_d1_hat", "tau_d2_hat"]) == pytest.approx(expected, rel=1e-12)


def test_a_first_sample_of_zeros_is_no_measurement(fmus):
    """A host that leaves the inputs at 0 through initialization and the first step: the observer
    starts from the first sample that is the plant's, as one that got that sample first."""
    h = 1e-3
    zero = dict.fromkeys(_sample(0, h), 0.0)
    with Slave(fmus["WipObserver"], "late") as late, Slave(fmus["WipObserver"], "first") as first:
        late.initialize(0.0, {**zero, "theta_b": 0.0})
        assert late.step(0.0, h)
        late.set(_sample(1, h))
        first.initialize(h, _sample(1, h))
        for k in range(1, 100):
            assert late.step(k * h, h)
            assert first.step(k * h, h)
            late.set(_sample(k + 1, h))
            first.set(_sample(k + 1, h))
            assert late.get(["tau_d1_hat", "tau_d2_hat"]) == first.get(["tau_d1_hat", "tau_d2_hat"])
