"""Wheeled inverted pendulum, eq. (1)-(3) in the paper's summed-rows form (MODEL.md).

State ``(theta_w, theta_b, omega_w, omega_b)``: wheel angle, body pitch from the upright [rad]
and their rates [rad/s]. Inputs: motor torque ``u`` between body and wheel [N.m] and external
disturbance ``tau_ex`` [N.m], acting on the first row.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from .parameters import BodyWheel, Friction

Matrix2 = tuple[tuple[float, float], tuple[float, float]]
Vector2 = tuple[float, float]
State = tuple[float, float, float, float]


def mass_matrix(body: BodyWheel, theta_b: float) -> Matrix2:
    """M(q) of eq. (2), summed-rows form [kg.m2]."""
    m11, m12c = body.m11, body.m12 * math.cos(theta_b)
    return ((m11, m12c), (m11 + m12c, body.m22 + m12c))


def mass_matrix_det(body: BodyWheel, theta_b: float) -> float:
    """det M(q) = m11 m22 - m12^2 cos^2 q2 [kg2.m4], the same for both forms."""
    m12c = body.m12 * math.cos(theta_b)
    return body.m11 * body.m22 - m12c * m12c


def bias_forces(body: BodyWheel, theta_b: float, omega_b: float) -> Vector2:
    """N(q, q') of eq. (2) [N.m]: centrifugal and gravity terms."""
    s = math.sin(theta_b)
    centrifugal = -body.m12 * omega_b * omega_b * s
    return (centrifugal, -body.G_b * s + centrifugal)


def bind_accelerations(body: BodyWheel, friction: Friction) -> Callable[[float, float, float, float], Vector2]:
    """The function ``(theta_b, omega_w, omega_b, drive) -> (alpha_w, alpha_b)`` [rad/s2] of eq. (1),
    M q'' = tau + tau_ext - N - F with ``drive = u + tau_ex`` [N.m], for this body and friction.

    M of :func:`mass_matrix`, N of :func:`bias_forces` and F(q') = [(D_w + D_b) q1' - D_b q2',
    D_w q1'] (MODEL.md's fix of its second row) written out, with Cramer's rule, and the constants
    bound once: the FMU evaluates it four times per RK4 substep.
    """
    m11, m12, m22, G_b = body.m11, body.m12, body.m22, body.G_b
    D_b, D_wb, D_w = friction.D_b, friction.D_w + friction.D_b, friction.D_w
    sin, cos = math.sin, math.cos

    def accelerations(theta_b: float, omega_w: float, omega_b: float, drive: float) -> Vector2:
        s = sin(theta_b)
        m12c = m12 * cos(theta_b)
        centrifugal = m12 * omega_b * omega_b * s  # -N1
        r1 = drive + centrifugal - D_wb * omega_w + D_b * omega_b
        r2 = G_b * s + centrifugal - D_w * omega_w
        a, b, c, d = m11, m12c, m11 + m12c, m22 + m12c
        det = a * d - b * c
        return (d * r1 - b * r2) / det, (a * r2 - c * r1) / det

    return accelerations


def accelerations(body: BodyWheel, friction: Friction, state: State, u: float, tau_ex: float) -> Vector2:
    """(alpha_w, alpha_b) = q'' [rad/s2] from eq. (1): M q'' = tau + tau_ext - N - F."""
    return bind_accelerations(body, friction)(state[1], state[2], state[3], u + tau_ex)


def derivative(body: BodyWheel, friction: Friction, state: State, u: float, tau_ex: float) -> State:
    """Time derivative of the state, eq. (30)-(31)."""
    alpha_w, alpha_b = accelerations(body, friction, state, u, tau_ex)
    return (state[2], state[3], alpha_w, alpha_b)


def mechanical_energy(body: BodyWheel, state: State) -> float:
    """Kinetic plus potential energy [J]; constant without friction and torques.

    Uses the physical (symmetric) inertia matrix [[m11, m12 cos q2], [m12 cos q2, m22]] and the
    potential m_b g l cos q2 of the body's centre of gravity above the axle.
    """
    _, theta_b, omega_w, omega_b = state
    m12c = body.m12 * math.cos(theta_b)
    kinetic = 0.5 * (body.m11 * omega_w**2 + 2.0 * m12c * omega_w * omega_b + body.m22 * omega_b**2)
    return kinetic + body.G_b * math.cos(theta_b)
