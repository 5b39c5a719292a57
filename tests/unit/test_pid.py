"""The PID baseline's law against analytic values: the filter's exact lag, the integral of a
constant error, the back-calculation's fixed point under the limit, a ramp's filtered derivative,
and the closed loop of the linearized nominal model it was tuned on."""

import math

import numpy as np
import pytest

from wip_fmu.model import pid, plant
from wip_fmu.model.parameters import NOMINAL_BODY, Friction
from wip_fmu.model.pid import PidGains, PidState

GAINS = PidGains()


def test_the_error_leans_against_the_wheel_rate():
    assert pid.pitch_error(GAINS, 0.1, 2.0, 0.03) == pytest.approx(0.1 - 0.03 + GAINS.k_w * 2.0, abs=1e-16)


def test_the_first_sample_gives_no_derivative_kick():
    out = pid.law(GAINS, pid.start(-0.2), -0.2, 0.0)
    assert out.u == out.u_demand == pytest.approx(GAINS.k_p * -0.2, rel=1e-15)


@pytest.mark.parametrize("h", [1e-4, 1e-3, 0.02])
def test_the_filter_lags_a_held_pitch_exactly(h):
    """x_d' = (theta_b - x_d) / T_d with theta_b held: x_d(t) = theta_b + (x_d(0) - theta_b) e^(-t/T_d);
    ten steps of h are one step of 10 h."""
    state = PidState(0.0, 0.0)
    out = pid.law(GAINS, state, 0.1, 0.0)
    ten = state
    for _ in range(10):
        ten = pid.advance(GAINS, ten, out._replace(u=out.u_demand), h)
    once = pid.advance(GAINS, state, out._replace(u=out.u_demand), 10 * h)
    assert ten.filtered == pytest.approx(0.1 * (1 - math.exp(-10 * h / GAINS.T_d)), rel=1e-12)
    assert ten.filtered == pytest.approx(once.filtered, rel=1e-12)


def test_the_integral_of_a_constant_error_grows_linearly():
    gains, state, e, h = PidGains(k_d=0.0), PidState(0.0, 0.05), 0.05, 1e-3
    for _ in range(500):
        state = pid.advance(gains, state, pid.law(gains, state, e, 0.0), h)
    assert state.integral == pytest.approx(gains.k_i * e * 500 * h, rel=1e-12)


def test_under_the_limit_the_integral_stops_where_back_calculation_balances_it():
    """Saturated at u_max with a constant error: I' = k_i e + (u_max - k_p e - I) / T_t = 0 at
    I = u_max - k_p e + k_i e T_t (no derivative: the pitch is held), where it stays."""
    gains, e, u_max, h = PidGains(k_d=0.0), 0.1, 300.0, 1e-4
    state = PidState(0.0, e)
    for _ in range(40_000):  # 80 tracking times
        out = pid.law(gains, state, e, 0.0, u_max=u_max)
        assert out.u == u_max
        state = pid.advance(gains, state, out, h)
    assert state.integral == pytest.approx(u_max - gains.k_p * e + gains.k_i * e * gains.T_t, rel=1e-9)


def test_without_back_calculation_the_integral_winds_up():
    gains, e, h = PidGains(k_d=0.0, T_t=math.inf), 0.1, 1e-4
    state = PidState(0.0, e)
    for _ in range(10_000):
        state = pid.advance(gains, state, pid.law(gains, state, e, 0.0, u_max=300.0), h)
    assert state.integral == pytest.approx(gains.k_i * e * 1.0, rel=1e-9)  # 2000 N.m, far past the limit


def test_a_ramps_filtered_derivative_settles_at_the_discrete_lags_value():
    """theta_b = a t sampled every h: theta_b - x_d settles at a h / (1 - e^(-h/T_d)), so the
    derivative term at k_d a h / ((1 - e^(-h/T_d)) T_d), which tends to k_d a as h / T_d -> 0."""
    gains, a, h = PidGains(k_p=0.0, k_i=0.0), 0.5, 1e-4
    state = pid.start(0.0)
    for k in range(2000):  # 40 filter time constants
        out = pid.law(gains, state, a * k * h, 0.0)
        state = pid.advance(gains, state, out, h)
    lag = a * h / (1 - math.exp(-h / gains.T_d))
    assert out.u == pytest.approx(gains.k_d * lag / gains.T_d, rel=1e-9)
    assert out.u == pytest.approx(gains.k_d * a, rel=h / gains.T_d)


def test_the_default_gains_make_the_linearized_nominal_loop_stable():
    """Eigenvalues of the nominal plant linearized about upright with the continuous PID (states:
    theta_w, theta_b, omega_w, omega_b, I, x_d): all in the left half-plane but the wheel angle's
    0 (the PID does not hold the wheel's position: nothing depends on theta_w)."""
    friction, eps = Friction(), 1e-7

    def f(x, u):
        return np.array(plant.derivative(NOMINAL_BODY, friction, tuple(x), u, 0.0))

    zero = np.zeros(4)
    a = np.column_stack(
        [(f(zero + eps * np.eye(4)[i], 0.0) - f(zero - eps * np.eye(4)[i], 0.0)) / (2 * eps) for i in range(4)]
    )
    b = (f(zero, eps) - f(zero, -eps)) / (2 * eps)
    g = GAINS
    # u = k_p e + I + k_d (theta_b - x_d) / T_d, e = theta_b + k_w omega_w; I' = k_i e; x_d' = (theta_b - x_d) / T_d
    e_row = np.array([0.0, 1.0, g.k_w, 0.0, 0.0, 0.0])
    u_row = g.k_p * e_row + np.array([0.0, g.k_d / g.T_d, 0.0, 0.0, 1.0, -g.k_d / g.T_d])
    closed = np.zeros((6, 6))
    closed[:4, :4] = a
    closed[:4] += np.outer(b, u_row)
    closed[4] = g.k_i * e_row
    closed[5] = np.array([0.0, 1.0, 0.0, 0.0, 0.0, -1.0]) / g.T_d
    assert not closed[:, 0].any()
    assert np.max(np.linalg.eigvals(closed[1:, 1:]).real) < -0.5
