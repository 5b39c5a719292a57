"""The LQR baseline's gains: the Riccati equation's solution, a stable closed loop, the FMU's defaults."""

import numpy as np
import pytest
from scipy.linalg import solve_continuous_lyapunov

from wip_fmu.fmi.lqr import DEFAULT_GAINS
from wip_fmu.lqr_design import Q_DEFAULT, R_DEFAULT, gains, linearized
from wip_fmu.model import plant
from wip_fmu.model.parameters import NOMINAL_BODY, Friction


def test_linearization_is_the_jacobian_of_the_nonlinear_model():
    a, b = linearized(NOMINAL_BODY)
    no_friction = Friction(0.0, 0.0)
    eps = 1e-7

    def f(x, u):
        return np.array(plant.derivative(NOMINAL_BODY, no_friction, tuple(x), u, 0.0))

    jacobian = np.column_stack(
        [(f(np.eye(4)[i] * eps, 0.0) - f(-np.eye(4)[i] * eps, 0.0)) / (2 * eps) for i in range(4)]
    )
    np.testing.assert_allclose(a, jacobian, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(b[:, 0], (f(np.zeros(4), eps) - f(np.zeros(4), -eps)) / (2 * eps), rtol=1e-6)


def closed_loop_cost(a, b, q, r, gain) -> np.ndarray:
    """P with x0' P x0 = the integral of x'Qx + u'Ru from x0 under u = -Kx: one Lyapunov equation,
    (A - BK)' P + P (A - BK) + Q + K'RK = 0."""
    closed = a - b @ gain
    return solve_continuous_lyapunov(closed.T, -(q + r * gain.T @ gain))


def test_gains_solve_the_riccati_equation_and_stabilize():
    a, b = linearized(NOMINAL_BODY)
    k = np.array(gains(NOMINAL_BODY)).reshape(1, 4)
    assert np.all(np.linalg.eigvals(a - b @ k).real < 0)
    q, r = np.diag(Q_DEFAULT), R_DEFAULT
    p = closed_loop_cost(a, b, q, r, k)
    # the cost matrix of K solves the algebraic Riccati equation, and K = R^-1 B'P
    residual = a.T @ p + p @ a - p @ b @ b.T @ p / r + q
    assert np.max(np.abs(residual)) < 1e-8 * np.max(np.abs(p))
    np.testing.assert_allclose(k, b.T @ p / r, rtol=1e-8)
    # K is optimal: from any x(0), any nearby gain costs more
    x0 = np.array([0.0, 0.1, 0.0, 0.0])
    for factor in (0.9, 1.1):
        for i in range(4):
            other = k.copy()
            other[0, i] *= factor
            assert x0 @ closed_loop_cost(a, b, q, r, other) @ x0 > x0 @ p @ x0


def test_the_fmu_defaults_are_the_gains_of_table_2():
    np.testing.assert_allclose(DEFAULT_GAINS, gains(NOMINAL_BODY, Q_DEFAULT, R_DEFAULT), rtol=1e-9)


@pytest.mark.parametrize("u_max", [0.0, 50.0])
def test_the_law_is_minus_k_x_and_the_limit_clamps_it(u_max):
    from wip_fmu.model.lqr import state_feedback

    k, x = (1.5, -2.0, 0.25, 3.0), (0.3, -0.1, 2.0, -7.0)
    u, demand = state_feedback(k, x, u_max)
    assert demand == pytest.approx(-float(np.dot(k, x)))
    assert u == (float(np.clip(demand, -u_max, u_max)) if u_max else demand)
