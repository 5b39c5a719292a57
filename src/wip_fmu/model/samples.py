"""Whether two samples of the body's pitch can be two points of one motion.

A host that makes no initial exchange leaves a component's inputs at zero, or at their start
values, until it first sets them from the plant: the observer and the controller take their
first sample for a measurement only when the next one continues it.
"""

from __future__ import annotations

#: how far the pitch may move in a step beyond what its rate at either end says, as a factor of
#: that rate (the mean value theorem gives 1 for a rate that peaks at an end of the step)
RATE_MARGIN = 2.0
#: what a pitch may move in a step whatever its rates [rad]: rounding
JITTER = 1e-9


def continues(theta_b0: float, omega_b0: float, theta_b1: float, omega_b1: float, h: float) -> bool:
    """Whether pitch ``theta_b1`` [rad] and rate ``omega_b1`` [rad/s] can follow ``theta_b0``,
    ``omega_b0`` after ``h`` [s]: the pitch moved no more than ``RATE_MARGIN`` times the larger
    rate allows. A jump from zero (or a start value) to the plant's pitch does not."""
    return abs(theta_b1 - theta_b0) <= RATE_MARGIN * h * max(abs(omega_b0), abs(omega_b1)) + JITTER
