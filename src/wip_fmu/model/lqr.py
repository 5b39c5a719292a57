"""The linear baseline's law: state feedback u = -K x of the unicycle (gains: wip_fmu.lqr_design)."""

from __future__ import annotations

from .controller import limit


def state_feedback(
    gains: tuple[float, float, float, float], state: tuple[float, float, float, float], u_max: float = 0.0
) -> tuple[float, float]:
    """(u, u_demand) [N.m]: u_demand = -(k1 theta_w + k2 theta_b + k3 omega_w + k4 omega_b) for
    x = (theta_w, theta_b, omega_w, omega_b) [rad, rad/s], and u that demand limited to |u| <= u_max
    (0: no limit)."""
    k1, k2, k3, k4 = gains
    theta_w, theta_b, omega_w, omega_b = state
    demand = -(k1 * theta_w + k2 * theta_b + k3 * omega_w + k4 * omega_b)
    return limit(demand, u_max), demand
