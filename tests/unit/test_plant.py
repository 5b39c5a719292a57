"""The plant's equations against the physical (symmetric) form they are derived from."""

import math

import numpy as np
import pytest

from wip_fmu.model import plant
from wip_fmu.model.parameters import TRUE_BODY, TRUE_FRICTION, Friction

STATES = [(0.0, 0.0, 0.0, 0.0), (1.0, -0.1745, 0.3, -0.2), (-2.0, 0.9, -1.5, 2.5), (0.3, -1.4, 4.0, -3.0)]


def physical_accelerations(state, u, tau_ex):
    """Lagrangian form: symmetric M, torque [u, -u] between body and wheel, relative drive friction."""
    b = TRUE_BODY
    _, q2, dq1, dq2 = state
    c, s = math.cos(q2), math.sin(q2)
    m = np.array([[b.m11, b.m12 * c], [b.m12 * c, b.m22]])
    n = np.array([-b.m12 * dq2**2 * s, -b.G_b * s])
    drive = TRUE_FRICTION.D_b * (dq1 - dq2)
    f = np.array([TRUE_FRICTION.D_w * dq1 + drive, -drive])
    tau = np.array([u + tau_ex, -(u + tau_ex)])
    return np.linalg.solve(m, tau - n - f)


@pytest.mark.parametrize("state", STATES)
@pytest.mark.parametrize("u, tau_ex", [(0.0, 0.0), (12.0, -3.0), (-40.0, 220.0)])
def test_summed_rows_form_equals_physical_form(state, u, tau_ex):
    assert plant.accelerations(TRUE_BODY, TRUE_FRICTION, state, u, tau_ex) == pytest.approx(
        physical_accelerations(state, u, tau_ex), rel=1e-12, abs=1e-12
    )


@pytest.mark.parametrize("theta_b", [0.0, 0.5, -1.2])
def test_determinant_matches_both_forms(theta_b):
    summed = np.array(plant.mass_matrix(TRUE_BODY, theta_b))
    c = math.cos(theta_b)
    symmetric = np.array([[TRUE_BODY.m11, TRUE_BODY.m12 * c], [TRUE_BODY.m12 * c, TRUE_BODY.m22]])
    assert plant.mass_matrix_det(TRUE_BODY, theta_b) == pytest.approx(np.linalg.det(summed), rel=1e-12)
    assert plant.mass_matrix_det(TRUE_BODY, theta_b) == pytest.approx(np.linalg.det(symmetric), rel=1e-12)


def test_energy_rate_is_minus_friction_power():
    """dE/dt = (u + tau_ex)(omega_w - omega_b) - friction power, from the physical form."""
    state, u, tau_ex = (0.0, 0.4, 1.3, -0.7), 5.0, -2.0
    alpha_w, alpha_b = plant.accelerations(TRUE_BODY, TRUE_FRICTION, state, u, tau_ex)
    eps = 1e-6
    ahead = (state[0] + eps * state[2], state[1] + eps * state[3], state[2] + eps * alpha_w, state[3] + eps * alpha_b)
    behind = (state[0] - eps * state[2], state[1] - eps * state[3], state[2] - eps * alpha_w, state[3] - eps * alpha_b)
    rate = (plant.mechanical_energy(TRUE_BODY, ahead) - plant.mechanical_energy(TRUE_BODY, behind)) / (2 * eps)
    dq1, dq2 = state[2], state[3]
    friction = TRUE_FRICTION.D_w * dq1**2 + TRUE_FRICTION.D_b * (dq1 - dq2) ** 2
    assert rate == pytest.approx((u + tau_ex) * (dq1 - dq2) - friction, rel=1e-6)


def test_no_friction_no_torque_upright_is_an_equilibrium():
    assert plant.derivative(TRUE_BODY, Friction(0.0, 0.0), (0.7, 0.0, 0.0, 0.0), 0.0, 0.0) == (0.0, 0.0, 0.0, 0.0)
