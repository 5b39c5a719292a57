"""The LQR baseline's gains: the Riccati equation's solution, a stable closed loop, the FMU's defaults."""

import numpy as np
import pytest
from scipy.linalg import expm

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


def test_gains_solve_the_riccati_equation_and_stabilize():
    a, b = linearized(NOMINAL_BODY)
    k = np.array(gains(NOMINAL_BODY)).reshape(1, 4)
    assert np.all(np.linalg.eigvals(a - b @ k).real < 0)
    # K is optimal: from x(0), the cost integral of x'Qx + u'Ru is larger for any nearby gain
    q, r = np.diag(Q_DEFAULT), R_DEFAULT
    x0 = np.array([0.0, 0.1, 0.0, 0.0])
    times = np.linspace(0.0, 30.0, 3001)

    def cost(gain):
        xs = [expm((a - b @ gain) * t) @ x0 for t in times]
        return np.trapezoid([x @ q @ x + r * (gain @ x)[0] ** 2 for x in xs], times)

    best = cost(k)
    for factor in (0.9, 1.1):
        for i in range(4):
            other = k.copy()
            other[0, i] *= factor
            assert cost(other) > best


def test_the_fmu_defaults_are_the_gains_of_table_2():
    np.testing.assert_allclose(DEFAULT_GAINS, gains(NOMINAL_BODY, Q_DEFAULT, R_DEFAULT), rtol=1e-9)


@pytest.mark.parametrize("u_max", [0.0, 50.0])
def test_the_law_is_minus_k_x_and_the_limit_clamps_it(u_max):
    from wip_fmu.model.lqr import state_feedback

    k, x = (1.5, -2.0, 0.25, 3.0), (0.3, -0.1, 2.0, -7.0)
    u, demand = state_feedback(k, x, u_max)
    assert demand == pytest.approx(-float(np.dot(k, x)))
    assert u == (float(np.clip(demand, -u_max, u_max)) if u_max else demand)
