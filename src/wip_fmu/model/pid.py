"""The PID baseline's law: a cascade of a wheel-rate loop and a body-pitch PID, with a filtered
derivative and back-calculation anti-windup against the actuator limit (not in the paper: the
baseline a control engineer already runs).

The wheel-rate loop leans the body against the wheel's speed: the pitch reference is
``theta_b_desired - k_w omega_w``, so that the error is ``e = theta_b - theta_b_desired + k_w omega_w``
[rad]. The torque demand is ``k_p e + I + k_d (theta_b - x_d) / T_d`` [N.m]: the derivative acts on
the measured pitch alone (no kick from a reference step or the wheel loop), filtered: ``x_d`` [rad]
follows ``theta_b`` with the time constant ``T_d`` (the derivative ``k_d s / (T_d s + 1)``). The
integral ``I`` [N.m] grows by ``k_i e`` and is pulled back by ``(u - u_demand) / T_t`` while the
limit holds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from .controller import limit


@dataclass(frozen=True)
class PidGains:
    """k_p [N.m/rad], k_i [N.m/(rad.s)], k_d [N.m.s/rad], T_d [s] (the derivative filter's time
    constant), T_t [s] (the anti-windup's tracking time), k_w [s] (the wheel-rate loop: rad of pitch
    per rad/s of the wheel).
    Tuned on Table 2's nominal model, see docs/model.md."""

    k_p: float = 5000.0
    k_i: float = 20000.0
    k_d: float = 1000.0
    T_d: float = 0.005
    T_t: float = 0.05
    k_w: float = 0.01


class PidState(NamedTuple):
    """What the law remembers between samples: the integral ``I`` [N.m] and the derivative
    filter's state ``x_d`` [rad] (the filtered pitch)."""

    integral: float
    filtered: float


class PidOutput(NamedTuple):
    """One evaluation of the law: torque ``u`` (limited) and ``u_demand`` (unlimited) [N.m], the
    pitch error ``e`` and the pitch ``theta_b`` it was evaluated at [rad]."""

    u: float
    u_demand: float
    e: float
    theta_b: float


def pitch_error(gains: PidGains, theta_b: float, omega_w: float, theta_b_desired: float = 0.0) -> float:
    """e = theta_b - (theta_b_desired - k_w omega_w) [rad]: the pitch against the wheel loop's reference."""
    return theta_b - theta_b_desired + gains.k_w * omega_w


def start(theta_b: float) -> PidState:
    """The state at the first sample: no integral, the filter at the pitch (no derivative kick)."""
    return PidState(0.0, theta_b)


def law(
    gains: PidGains, state: PidState, theta_b: float, omega_w: float, theta_b_desired: float = 0.0, u_max: float = 0.0
) -> PidOutput:
    """The torque at pitch ``theta_b`` [rad] and wheel rate ``omega_w`` [rad/s] in ``state``,
    limited to |u| <= u_max (0: no limit)."""
    e = pitch_error(gains, theta_b, omega_w, theta_b_desired)
    demand = gains.k_p * e + state.integral + gains.k_d * (theta_b - state.filtered) / gains.T_d
    return PidOutput(limit(demand, u_max), demand, e, theta_b)


def advance(gains: PidGains, state: PidState, out: PidOutput, h: float) -> PidState:
    """The state ``h`` [s] later with the pitch, the error and the torque of ``out`` held over the interval:
    the filter exactly (a first-order lag of a constant), the integral by its rate at the start."""
    decay = math.exp(-h / gains.T_d)
    filtered = out.theta_b + (state.filtered - out.theta_b) * decay
    integral = state.integral + h * (gains.k_i * out.e + (out.u - out.u_demand) / gains.T_t)
    return PidState(integral, filtered)
