"""A monolithic continuous-time reference of the closed loop (scipy, tight tolerance).

The same equations as the FMUs, integrated as one ODE with continuous u and continuous
measurements: an independent road to the answer the co-simulation of the plant, observer and controller FMUs gives.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from .errors import RunError
from .model import controller, observer, plant
from .model.controller import ControlOutput, TsmcGains
from .model.observer import ObserverGains
from .model.parameters import NOMINAL_BODY, PAPER_INITIAL_STATE, TRUE_BODY, TRUE_FRICTION, BodyWheel, Friction


@dataclass(frozen=True)
class ClosedLoop:
    body: BodyWheel = TRUE_BODY
    friction: Friction = TRUE_FRICTION
    nominal: BodyWheel = NOMINAL_BODY
    gains: TsmcGains = TsmcGains()
    observer_gains: tuple[tuple[float, float], tuple[float, float]] = ObserverGains().matrix
    initial_state: tuple[float, float, float, float] = PAPER_INITIAL_STATE
    z0: tuple[float, float] = (0.0, 0.0)
    theta_b_desired: float = 0.0
    u_max: float = 0.0


def paper_disturbance(body: BodyWheel = TRUE_BODY) -> Callable[[float], float]:
    """tau_ex(t) = (1/3) m_b g l sin(2 t + pi/2) [N.m], eq. (32), written out here on purpose (and
    for arrays of t): the tests hold the scenarios' disturbance code against it."""
    amplitude = body.G_b / 3.0
    return lambda t: amplitude * np.sin(2.0 * t + np.pi / 2.0)


def simulate_reference(
    loop: ClosedLoop,
    tau_ex: Callable[[float], float],
    t_end: float,
    times: np.ndarray,
    rtol: float = 1e-10,
    atol: float = 1e-12,
) -> dict[str, np.ndarray]:
    """Integrate the closed loop; returns the state, the estimates and u at ``times``."""
    e0 = loop.initial_state[1] - loop.theta_b_desired
    de0 = loop.initial_state[3]
    accelerations = plant.bind_accelerations(loop.body, loop.friction)
    z_rate = observer.bind_z_rate(loop.nominal, loop.observer_gains)
    T_f = loop.gains.T_f
    # the terminal phase is [0, T_f); the first piece ends at T_f and takes the cubic's left limit there
    last_of_first = T_f * (1.0 - 2e-9)

    def law(t: float, x: Sequence[float], first: bool) -> tuple[ControlOutput, tuple[float, float]]:
        theta_w, theta_b, omega_w, omega_b, z1, z2 = x
        tau_hat = observer.estimate(loop.observer_gains, (z1, z2), omega_w, omega_b)
        v, dv, ddv = controller.terminal_function(min(t, last_of_first) if first else t, e0, de0, T_f)
        out = controller.control_law(
            loop.nominal, loop.gains, theta_b, omega_b, *tau_hat, theta_b - loop.theta_b_desired, v, dv, ddv, loop.u_max
        )
        return out, tau_hat

    def rhs(t: float, x: Sequence[float], first: bool) -> list[float]:
        out, _ = law(t, x, first)
        alpha = accelerations(x[1], x[2], x[3], out.u + tau_ex(t))
        return [x[2], x[3], *alpha, *z_rate(x[4], x[5], x[1], x[2], x[3], out.u)]

    # v'' jumps at T_f: integrate the two pieces apart so the solver does not straddle it
    pieces = [(0.0, min(T_f, t_end), True), (T_f, t_end, False)] if t_end > T_f else [(0.0, t_end, True)]
    x0 = [*loop.initial_state, *loop.z0]
    solutions = []
    for a, b, first in pieces:
        sol = solve_ivp(rhs, (a, b), x0, args=(first,), method="DOP853", rtol=rtol, atol=atol, dense_output=True)
        if not sol.success:
            raise RunError(f"reference integration failed: {sol.message}")
        solutions.append((sol, first))
        x0 = sol.y[:, -1]
    names = ["theta_w", "theta_b", "omega_w", "omega_b", "z1", "z2"]
    out = {name: np.empty(len(times)) for name in [*names, "u", "s", "tau_d1_hat", "tau_d2_hat"]}
    for i, t in enumerate(times):
        sol, first = solutions[0] if t < T_f or len(solutions) == 1 else solutions[1]
        x = sol.sol(t)
        for name, value in zip(names, x):
            out[name][i] = value
        law_out, tau_hat = law(t, x, first)
        out["u"][i], out["s"][i] = law_out.u, law_out.s
        out["tau_d1_hat"][i], out["tau_d2_hat"][i] = tau_hat
    return out
