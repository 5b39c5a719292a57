"""Fixed-step classical Runge-Kutta integration, independent of the communication step."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

Derivative = Callable[[float, tuple[float, ...]], Sequence[float]]


#: the most substeps one communication step may take (a bound on the time one call can run)
MAX_SUBSTEPS = 10**6


def substep_count(interval: float, max_step: float) -> int:
    """Number of equal substeps of at most ``max_step`` [s] that cover ``interval`` [s].

    The small slack keeps an interval that is a whole multiple of ``max_step`` (up to rounding)
    from getting one substep more.
    """
    count = math.ceil(interval / max_step * (1.0 - 1e-12))
    return count if count > 1 else 1  # max(1, count) without a call: twice per communication step


def rk4_step(f: Derivative, t: float, x: tuple[float, ...], h: float) -> tuple[float, ...]:
    """One classical fourth-order Runge-Kutta step of size ``h`` from ``(t, x)``."""
    half = 0.5 * h
    k1 = f(t, x)
    k2 = f(t + half, tuple(xi + half * ki for xi, ki in zip(x, k1)))
    k3 = f(t + half, tuple(xi + half * ki for xi, ki in zip(x, k2)))
    k4 = f(t + h, tuple(xi + h * ki for xi, ki in zip(x, k3)))
    sixth = h / 6.0
    return tuple(xi + sixth * (a + 2.0 * b + 2.0 * c + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4))


def rk4_step_2(
    f: Callable[[float, float, float], tuple[float, float]], t: float, x: tuple[float, ...], h: float
) -> tuple[float, float]:
    """:func:`rk4_step` for two states, with ``f(t, x1, x2) -> (x1', x2')``, written out."""
    x1, x2 = x
    half = 0.5 * h
    a1, b1 = f(t, x1, x2)
    a2, b2 = f(t + half, x1 + half * a1, x2 + half * b1)
    a3, b3 = f(t + half, x1 + half * a2, x2 + half * b2)
    a4, b4 = f(t + h, x1 + h * a3, x2 + h * b3)
    sixth = h / 6.0
    return x1 + sixth * (a1 + 2.0 * (a2 + a3) + a4), x2 + sixth * (b1 + 2.0 * (b2 + b3) + b4)


def rk4_step_mechanical(
    accel: Callable[[float, float, float], tuple[float, float]], t: float, x: tuple[float, ...], h: float
) -> tuple[float, float, float, float]:
    """:func:`rk4_step` for ``x = (q1, q2, v1, v2)``, ``q' = v``, ``v' = accel(q2, v1, v2)``: two
    coordinates, the first cyclic (absent from the accelerations), an autonomous system; written out."""
    q1, q2, v1, v2 = x
    half = 0.5 * h
    a1, b1 = accel(q2, v1, v2)
    v1b, v2b = v1 + half * a1, v2 + half * b1
    a2, b2 = accel(q2 + half * v2, v1b, v2b)
    v1c, v2c = v1 + half * a2, v2 + half * b2
    a3, b3 = accel(q2 + half * v2b, v1c, v2c)
    v1d, v2d = v1 + h * a3, v2 + h * b3
    a4, b4 = accel(q2 + h * v2c, v1d, v2d)
    sixth = h / 6.0
    return (
        q1 + sixth * (v1 + 2.0 * (v1b + v1c) + v1d),
        q2 + sixth * (v2 + 2.0 * (v2b + v2c) + v2d),
        v1 + sixth * (a1 + 2.0 * (a2 + a3) + a4),
        v2 + sixth * (b1 + 2.0 * (b2 + b3) + b4),
    )


Stepper = Callable[[Callable, float, tuple[float, ...], float], tuple[float, ...]]


def integrate(
    f: Callable,
    t: float,
    x: tuple[float, ...],
    interval: float,
    max_step: float,
    stop: Callable[[tuple[float, ...]], bool] | None = None,
    step: Stepper = rk4_step,
) -> tuple[float, tuple[float, ...], bool]:
    """Integrate ``x' = f(t, x)`` over ``interval`` in equal RK4 substeps of at most ``max_step``
    (``step``: :func:`rk4_step` or one of its written-out forms, with their own ``f``).

    Returns ``(t_end, x_end, stopped)``. When ``stop(x)`` becomes true after a substep the
    integration ends there, ``stopped`` is true and ``t_end`` is that substep's end.
    """
    n = substep_count(interval, max_step)
    h = interval / n
    for k in range(n):
        x = step(f, t + k * h, x, h)
        if stop is not None and stop(x):
            return t + (k + 1) * h, x, True
    return t + interval, x, False
