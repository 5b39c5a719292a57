"""The controller's equations: terminal function boundary values and the sliding dynamics."""

import math

import numpy as np
import pytest

from wip_fmu.model import controller, plant
from wip_fmu.model.controller import TsmcGains
from wip_fmu.model.parameters import NOMINAL_BODY

GAINS = TsmcGains()


@pytest.mark.parametrize("e0, de0", [(-0.1745, 0.0), (0.3, -1.0), (0.0, 2.0)])
def test_terminal_function_boundary_values(e0, de0):
    T = GAINS.T_f
    v0, dv0, _ = controller.terminal_function(0.0, e0, de0, T)
    vT, dvT, _ = controller.terminal_function(T, e0, de0, T)
    assert (v0, dv0) == pytest.approx((e0, de0), abs=1e-15)
    assert (vT, dvT) == pytest.approx((0.0, 0.0), abs=1e-14)
    assert controller.terminal_function(T + 1e-9, e0, de0, T) == (0.0, 0.0, 0.0)


def test_terminal_function_derivatives_are_consistent():
    e0, de0, T, h = -0.1745, 0.2, 0.5, 1e-6
    for tau in (0.05, 0.2, 0.45):
        v_m, dv_m, _ = controller.terminal_function(tau - h, e0, de0, T)
        v_p, dv_p, _ = controller.terminal_function(tau + h, e0, de0, T)
        _, dv, ddv = controller.terminal_function(tau, e0, de0, T)
        assert dv == pytest.approx((v_p - v_m) / (2 * h), rel=1e-7)
        assert ddv == pytest.approx((dv_p - dv_m) / (2 * h), rel=1e-6)


def test_authors_variant_uses_halved_factors():
    e, de, T, tau = -0.1, 0.3, 0.5, 0.2
    a0, a1, a2, a3 = controller.cubic_coefficients(e, de, T)
    _, dv, ddv = controller.terminal_function(tau, e, de, T, authors=True)
    assert (dv, ddv) == pytest.approx((a1 + 2 * a2 * tau + 1.5 * a3 * tau**2, 2 * a2 + 3 * a3 * tau))


@pytest.mark.parametrize(
    "s, phi, expected", [(0.005, 0.01, 0.5), (-0.02, 0.01, -1.0), (0.3, 0.01, 1.0), (0.0, 0.01, 0.0)]
)
def test_sat(s, phi, expected):
    assert controller.sat(s, phi) == pytest.approx(expected)


@pytest.mark.parametrize("theta_b, omega_b, tau", [(-0.1745, 0.0, 0.1), (0.05, -0.3, 0.3), (0.2, 0.5, 0.7)])
def test_law_gives_nominal_sliding_dynamics(theta_b, omega_b, tau):
    """With tau_d_hat = tau_d, the nominal model under the law has s' = -K sat(s) / det M_hat."""
    tau_d = (150.0, -20.0)
    e = theta_b
    v, dv, ddv = controller.terminal_function(tau, -0.1745, 0.0, GAINS.T_f)
    out = controller.control_law(NOMINAL_BODY, GAINS, theta_b, omega_b, *tau_d, e, v, dv, ddv)
    # nominal model, eq. (7), solved independently of eq. (16)
    m_hat = np.array(plant.mass_matrix(NOMINAL_BODY, theta_b))
    n_hat = np.array(plant.bias_forces(NOMINAL_BODY, theta_b, omega_b))
    q_ddot = np.linalg.solve(m_hat, np.array([out.u, 0.0]) + np.array(tau_d) - n_hat)
    assert controller.body_acceleration(NOMINAL_BODY, theta_b, omega_b, out.u, *tau_d) == pytest.approx(q_ddot[1])
    s_dot = q_ddot[1] + GAINS.c_smc * omega_b - (ddv + GAINS.c_smc * dv)
    k = controller.switching_gain(NOMINAL_BODY, GAINS, theta_b)
    expected = -k * controller.sat(out.s, GAINS.phi) / np.linalg.det(m_hat)
    assert s_dot == pytest.approx(expected, rel=1e-8, abs=1e-9)


def test_initial_sliding_variable_is_zero():
    e0, de0 = -0.1745, 0.4
    v, dv, ddv = controller.terminal_function(0.0, e0, de0, GAINS.T_f)
    out = controller.control_law(NOMINAL_BODY, GAINS, e0, de0, 0.0, 0.0, e0, v, dv, ddv)
    assert out.s == pytest.approx(0.0, abs=1e-15)


def test_actuator_limit():
    v, dv, ddv = controller.terminal_function(0.0, -0.1745, 0.0, GAINS.T_f)
    free = controller.control_law(NOMINAL_BODY, GAINS, -0.1745, 0.0, 0.0, 0.0, -0.1745, v, dv, ddv)
    limited = controller.control_law(NOMINAL_BODY, GAINS, -0.1745, 0.0, 0.0, 0.0, -0.1745, v, dv, ddv, u_max=50.0)
    assert abs(free.u) > 50.0 and limited.u == math.copysign(50.0, free.u) and limited.u_demand == free.u


@pytest.mark.parametrize("u_max", [50.0, 0.0, -1.0, math.inf])
@pytest.mark.parametrize("torque", [-80.0, -50.0, -0.0, 0.0, 12.5, 50.0, 80.0, math.inf, -math.inf])
def test_the_limit_clamps_to_plus_minus_u_max_and_zero_means_none(torque, u_max):
    """|u| <= u_max for u_max > 0 (the clamp: the torque itself inside, the bound beyond it),
    the torque unchanged for u_max <= 0; the same float, signed zeros included."""
    limited = controller.limit(torque, u_max)
    if u_max > 0.0 and abs(torque) > u_max:
        expected = math.copysign(u_max, torque)
    else:
        expected = torque
    assert limited == expected and math.copysign(1.0, limited) == math.copysign(1.0, expected)
