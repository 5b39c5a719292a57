"""Terminal sliding mode controller, eq. (16)-(28) (MODEL.md).

``e = theta_b - theta_b_desired`` [rad]; the terminal function ``v`` [rad] is a cubic that starts
at ``(e(t0), e'(t0))`` and reaches ``v = v' = 0`` at ``t0 + T_f``. Times are relative to ``t0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from .parameters import BodyWheel


@dataclass(frozen=True)
class TsmcGains:
    """c_smc [1/s], T_f [s], phi [rad/s] (boundary layer), gamma [kg2.m4/s2], d1, d2 [N.m]."""

    c_smc: float = 6.0
    T_f: float = 0.5
    phi: float = 0.01
    gamma: float = 3.0
    d1: float = 1.0
    d2: float = 6.0


class ControlOutput(NamedTuple):
    """One evaluation of the law: torque ``u`` (limited) and ``u_demand`` (unlimited) [N.m],
    sliding variable ``s`` and terminal term ``w`` [rad/s], terminal function ``v`` and error ``e`` [rad]."""

    u: float
    u_demand: float
    s: float
    w: float
    v: float
    e: float


def cubic_coefficients(e0: float, de0: float, T_f: float) -> tuple[float, float, float, float]:
    """(a0, a1, a2, a3) of eq. (20): v(0) = e0, v'(0) = de0, v(T_f) = v'(T_f) = 0."""
    a2 = -3.0 * e0 / T_f**2 - 2.0 * de0 / T_f
    a3 = 2.0 * e0 / T_f**3 + de0 / T_f**2
    return e0, de0, a2, a3


def terminal_function(
    tau: float, e0: float, de0: float, T_f: float, authors: bool = False
) -> tuple[float, float, float]:
    """(v, v', v'') at time ``tau`` [s] after the start of the terminal phase, eq. (20).

    ``authors`` reproduces the authors' implementation (MODEL.md, "Why Figure 8 differs"):
    the caller passes the live error as ``e0, de0`` and the derivatives use the factors 3/2
    and 3 where the exact cubic has 3 and 6.

    The terminal phase is [0, T_f): at T_f, where v'' jumps, the phase is over. Times within
    1e-9 T_f of T_f count as T_f, so that a host whose time carries rounding (float steps
    added up) switches at the same communication point as one that counts exactly.
    """
    if tau < 0.0 or tau >= T_f * (1.0 - 1e-9):
        return 0.0, 0.0, 0.0
    a0, a1, a2, a3 = cubic_coefficients(e0, de0, T_f)
    v = a0 + tau * (a1 + tau * (a2 + tau * a3))
    if authors:
        return v, a1 + 2.0 * a2 * tau + 1.5 * a3 * tau * tau, 2.0 * a2 + 3.0 * a3 * tau
    return v, a1 + 2.0 * a2 * tau + 3.0 * a3 * tau * tau, 2.0 * a2 + 6.0 * a3 * tau


def limit(torque: float, u_max: float) -> float:
    """The actuator limit: ``torque`` [N.m] clamped to |u| <= ``u_max`` (0: no limit)."""
    if not u_max > 0.0:
        return torque
    # max(-u_max, min(u_max, torque)) to the bit (a NaN gives u_max), without two calls per step
    below = torque if torque < u_max else u_max
    return below if below > -u_max else -u_max


def sat(s: float, phi: float) -> float:
    """Boundary-layer saturation, eq. (25)."""
    if abs(s) <= phi:
        return s / phi
    return math.copysign(1.0, s)


def switching_gain(nominal: BodyWheel, gains: TsmcGains, theta_b: float) -> float:
    """K = gamma + m11_hat d2 + (m11_hat + m12_hat cos q2) d1 [kg2.m4/s2], eq. (28)."""
    return _switching_gain(gains, nominal.m11, nominal.m11 + nominal.m12 * math.cos(theta_b))


def _switching_gain(gains: TsmcGains, m11: float, b: float) -> float:
    """eq. (28) with b = m11_hat + m12_hat cos q2 already at hand."""
    return gains.gamma + m11 * gains.d2 + b * gains.d1


def body_acceleration(
    nominal: BodyWheel, theta_b: float, omega_b: float, u: float, tau_d1: float, tau_d2: float
) -> float:
    """q2'' of the nominal model driven by u and the equivalent disturbance [rad/s2], eq. (16)."""
    c, s2 = math.cos(theta_b), math.sin(theta_b)
    m11, m12 = nominal.m11, nominal.m12
    b = m11 + m12 * c
    det = m11 * nominal.m22 - (m12 * c) ** 2
    return (m11 * nominal.G_b * s2 - m12 * m12 * omega_b**2 * s2 * c - b * u + m11 * tau_d2 - b * tau_d1) / det


def control_law(
    nominal: BodyWheel,
    gains: TsmcGains,
    theta_b: float,
    omega_b: float,
    tau_d1_hat: float,
    tau_d2_hat: float,
    e: float,
    v: float,
    dv: float,
    ddv: float,
    u_max: float = 0.0,
) -> ControlOutput:
    """The TSMC law eq. (23) with s of eq. (18)-(19); ``u_max`` > 0 limits |u| [N.m] (0: no limit).

    ``e`` is the pitch error [rad]; ``(v, dv, ddv)`` the terminal function and its derivatives.
    The desired pitch is constant, so e' = omega_b.
    """
    c, s2 = math.cos(theta_b), math.sin(theta_b)
    m11, m12 = nominal.m11, nominal.m12
    c_smc = gains.c_smc
    b = m11 + m12 * c
    det = m11 * nominal.m22 - m12 * m12 * c * c
    w = dv + c_smc * v
    s = omega_b + c_smc * e - w
    k = _switching_gain(gains, m11, b)
    u_demand = (
        m11 * nominal.G_b * s2
        - m12 * m12 * omega_b * omega_b * s2 * c
        + m11 * tau_d2_hat
        - b * tau_d1_hat
        + det * (c_smc * omega_b - ddv - c_smc * dv)
        + k * sat(s, gains.phi)
    ) / b
    u = limit(u_demand, u_max)
    return ControlOutput(u, u_demand, s, w, v, e)
