"""Fixed-step classical Runge-Kutta integration, independent of the communication step."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

Derivative = Callable[[float, tuple[float, ...]], Sequence[float]]


def substep_count(interval: float, max_step: float) -> int:
    """Number of equal substeps of at most ``max_step`` [s] that cover ``interval`` [s].

    The small slack keeps an interval that is a whole multiple of ``max_step`` (up to rounding)
    from getting one substep more.
    """
    return max(1, math.ceil(interval / max_step * (1.0 - 1e-12)))


def rk4_step(f: Derivative, t: float, x: tuple[float, ...], h: float) -> tuple[float, ...]:
    """One classical fourth-order Runge-Kutta step of size ``h`` from ``(t, x)``."""
    half = 0.5 * h
    k1 = f(t, x)
    k2 = f(t + half, tuple(xi + half * ki for xi, ki in zip(x, k1)))
    k3 = f(t + half, tuple(xi + half * ki for xi, ki in zip(x, k2)))
    k4 = f(t + h, tuple(xi + h * ki for xi, ki in zip(x, k3)))
    sixth = h / 6.0
    return tuple(xi + sixth * (a + 2.0 * b + 2.0 * c + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4))


def integrate(
    f: Derivative,
    t: float,
    x: tuple[float, ...],
    interval: float,
    max_step: float,
    stop: Callable[[tuple[float, ...]], bool] | None = None,
) -> tuple[float, tuple[float, ...], bool]:
    """Integrate ``x' = f(t, x)`` over ``interval`` in equal RK4 substeps of at most ``max_step``.

    Returns ``(t_end, x_end, stopped)``. When ``stop(x)`` becomes true after a substep the
    integration ends there, ``stopped`` is true and ``t_end`` is that substep's end.
    """
    n = substep_count(interval, max_step)
    h = interval / n
    for k in range(n):
        x = rk4_step(f, t + k * h, x, h)
        if stop is not None and stop(x):
            return t + (k + 1) * h, x, True
    return t + interval, x, False
