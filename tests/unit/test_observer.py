"""The observer's equations: the estimate error obeys e' = -L(q) e for a constant disturbance."""

import math

import numpy as np
import pytest

from wip_fmu.model import observer, plant
from wip_fmu.model.parameters import NOMINAL_BODY

GAINS = ((2000.0, 0.0), (0.0, 2000.0))


@pytest.mark.parametrize("gains", [GAINS, ((1500.0, 200.0), (-100.0, 900.0))])
@pytest.mark.parametrize("theta_b, omega_w, omega_b", [(0.0, 0.0, 0.0), (-0.17, 1.2, 0.4), (0.6, -2.0, -1.0)])
def test_estimate_error_dynamics(gains, theta_b, omega_w, omega_b):
    tau_d = np.array([37.0, -12.0])
    u, z = 8.0, (3.0, -4.0)
    m_hat = np.array(plant.mass_matrix(NOMINAL_BODY, theta_b))
    n_hat = np.array(plant.bias_forces(NOMINAL_BODY, theta_b, omega_b))
    # the motion that tau_d produces in the nominal model, eq. (7)
    q_ddot = np.linalg.solve(m_hat, np.array([u, 0.0]) + tau_d - n_hat)
    x = np.array(gains)
    z_dot = np.array(observer.z_rate(NOMINAL_BODY, gains, z, theta_b, omega_w, omega_b, u))
    estimate = np.array(observer.estimate(gains, z, omega_w, omega_b))
    estimate_dot = z_dot + x @ q_ddot
    l_matrix = x @ np.linalg.inv(m_hat)
    assert estimate_dot == pytest.approx(l_matrix @ (tau_d - estimate), rel=1e-10)
    assert np.array(observer.error_matrix(NOMINAL_BODY, gains, theta_b)) == pytest.approx(l_matrix, rel=1e-12)
    alpha = tuple(q_ddot)
    assert observer.equivalent_disturbance(NOMINAL_BODY, theta_b, omega_b, alpha, u) == pytest.approx(tau_d, rel=1e-10)


def test_paper_gains_give_stable_real_poles():
    eig = np.linalg.eigvals(np.array(observer.error_matrix(NOMINAL_BODY, GAINS, 0.0)))
    assert np.all(eig.real > 0) and math.isclose(observer.gain_det(GAINS), 4e6)
