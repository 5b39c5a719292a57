"""Nonlinear disturbance observer, eq. (4)-(16) (MODEL.md).

The observer uses the nominal model without friction; friction, model error and the external
torque make up the equivalent disturbance tau_d = M_hat q'' + N_hat - tau (eq. (6)-(7)).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from .parameters import BodyWheel
from .plant import Matrix2, Vector2, bias_forces, mass_matrix


@dataclass(frozen=True)
class ObserverGains:
    """The observer gain matrix X = [[c1, c2], [c3, c4]] [N.m.s/rad] of eq. (12)-(14); the
    defaults are the paper's, X = 2000 I."""

    c1: float = 2000.0
    c2: float = 0.0
    c3: float = 0.0
    c4: float = 2000.0

    @property
    def matrix(self) -> Matrix2:
        return (self.c1, self.c2), (self.c3, self.c4)


def gain_det(gains: Matrix2) -> float:
    """det X of the gain matrix X = [[c1, c2], [c3, c4]] [(N.m.s/rad)^2]."""
    (c1, c2), (c3, c4) = gains
    return c1 * c4 - c2 * c3


def equivalent_disturbance(nominal: BodyWheel, theta_b: float, omega_b: float, alpha: Vector2, u: float) -> Vector2:
    """tau_d = M_hat(q) q'' + N_hat(q, q') - tau [N.m], eq. (7): what the observer estimates."""
    (a, b), (c, d) = mass_matrix(nominal, theta_b)
    n1, n2 = bias_forces(nominal, theta_b, omega_b)
    return (a * alpha[0] + b * alpha[1] + n1 - u, c * alpha[0] + d * alpha[1] + n2)


def bind_z_rate(nominal: BodyWheel, gains: Matrix2) -> Callable[[float, float, float, float, float, float], Vector2]:
    """The function ``(z1, z2, theta_b, omega_w, omega_b, u) -> z'`` [N.m/s] of eq. (14),
    z' = X M_hat(q)^-1 [N_hat(q, q') - tau - X q' - z], for this nominal model and X.

    :func:`~.plant.mass_matrix` and :func:`~.plant.bias_forces` written out, with Cramer's rule,
    and the constants bound once: the FMU evaluates it four times per RK4 substep.
    """
    m11, m12, m22, G_b = nominal.m11, nominal.m12, nominal.m22, nominal.G_b
    (c1, c2), (c3, c4) = gains
    sin, cos = math.sin, math.cos

    def rate(z1: float, z2: float, theta_b: float, omega_w: float, omega_b: float, u: float) -> Vector2:
        s = sin(theta_b)
        m12c = m12 * cos(theta_b)
        n1 = -m12 * omega_b * omega_b * s
        r1 = n1 - u - (c1 * omega_w + c2 * omega_b) - z1
        r2 = n1 - G_b * s - (c3 * omega_w + c4 * omega_b) - z2
        a, b, c, d = m11, m12c, m11 + m12c, m22 + m12c
        det = a * d - b * c
        y1, y2 = (d * r1 - b * r2) / det, (a * r2 - c * r1) / det
        return c1 * y1 + c2 * y2, c3 * y1 + c4 * y2

    return rate


def z_rate(
    nominal: BodyWheel,
    gains: Matrix2,
    z: Vector2,
    theta_b: float,
    omega_w: float,
    omega_b: float,
    u: float,
) -> Vector2:
    """z' = X M_hat(q)^-1 [N_hat(q, q') - tau - X q' - z] [N.m/s], eq. (14)."""
    return bind_z_rate(nominal, gains)(z[0], z[1], theta_b, omega_w, omega_b, u)


def estimate(gains: Matrix2, z: Vector2, omega_w: float, omega_b: float) -> Vector2:
    """tau_d_hat = z + X q' [N.m], eq. (15)."""
    (c1, c2), (c3, c4) = gains
    return (z[0] + c1 * omega_w + c2 * omega_b, z[1] + c3 * omega_w + c4 * omega_b)


def error_matrix(nominal: BodyWheel, gains: Matrix2, theta_b: float) -> Matrix2:
    """L(q) = X M_hat(q)^-1, eq. (13): the estimate error obeys e' = -L e for a constant tau_d (eq. (11))."""
    (c1, c2), (c3, c4) = gains
    (a, b), (c, d) = mass_matrix(nominal, theta_b)
    det = a * d - b * c
    inv = ((d / det, -b / det), (-c / det, a / det))
    return (
        (c1 * inv[0][0] + c2 * inv[1][0], c1 * inv[0][1] + c2 * inv[1][1]),
        (c3 * inv[0][0] + c4 * inv[1][0], c3 * inv[0][1] + c4 * inv[1][1]),
    )
