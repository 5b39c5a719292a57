"""The linear baseline: LQR gains for the nominal model linearized about upright (scipy).

State x = (theta_w, theta_b, omega_w, omega_b) [rad, rad/s], input u [N.m], u = -K x.
Linearized at q2 = 0, q' = 0 in the summed-rows form of eq. (1)-(3), without friction (the
nominal model has none): M0 q'' = [u, 0] + [0, G_b q2], M0 = [[m11, m12], [m11 + m12, m22 + m12]].
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_continuous_are

from .model.parameters import BodyWheel

#: default weights: Q on (theta_w, theta_b, omega_w, omega_b), R on u
Q_DEFAULT = (1.0, 1000.0, 1.0, 100.0)
R_DEFAULT = 1e-3


def linearized(nominal: BodyWheel) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of x' = A x + B u about upright."""
    m0 = np.array([[nominal.m11, nominal.m12], [nominal.m11 + nominal.m12, nominal.m22 + nominal.m12]])
    m0_inv = np.linalg.inv(m0)
    a = np.zeros((4, 4))
    a[0, 2] = a[1, 3] = 1.0
    a[2:, 1] = m0_inv @ np.array([0.0, nominal.G_b])
    b = np.zeros((4, 1))
    b[2:, 0] = m0_inv @ np.array([1.0, 0.0])
    return a, b


def gains(nominal: BodyWheel, q: tuple[float, ...] = Q_DEFAULT, r: float = R_DEFAULT) -> tuple[float, ...]:
    """K = R^-1 B' P, P from the continuous algebraic Riccati equation (N.m/rad, N.m.s/rad)."""
    a, b = linearized(nominal)
    p = solve_continuous_are(a, b, np.diag(q), np.array([[r]]))
    return tuple(float(k) for k in (b.T @ p / r).ravel())
