"""A digital controller's timing, applied by the master's exchange (never by the FMUs, so that any
controller FMU gets it): a computation delay on the connections that carry the controller's
outputs to the plant, and the quantization of measured plant outputs on the connections that
carry them.

The delay ``d`` [s], ``d = (m + f) h`` with m whole steps and f in [0, 1): the torque the
controller computes from the samples at t_j acts on the plant from t_j + d until t_(j+1) + d. The
master keeps every value the controller gave at a communication point; over the step from t_k
the plant gets the one given at t_(k-m), and, when f > 0, the master splits the plant's step at
t_k + f h: the first part on the value of t_(k-m-1), the second on that of t_(k-m) (our FMUs take
a variable step). So a delay of any length acts exactly, not rounded to steps. Before the first
value arrives (t < t_0 + d) the plant's input keeps the value it started with.

Quantization of resolution q: a measured value v reaches the observer and the controller as
``q * round(v / q)`` (an encoder's step, rounded to the nearest; ties to even).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from .system import Port

#: a fraction of a step closer than this to 0 or 1 is taken as a whole number of steps (the split
#: of a step there would be shorter than a millionth of it)
WHOLE = 1e-6


@dataclass(frozen=True)
class Timing:
    """What the exchange applies: ``delay`` [s] on the connections into ``delayed`` (plant inputs
    fed by controller outputs); ``quantization``: measured output -> resolution."""

    delay: float = 0.0
    delayed: frozenset[Port] = frozenset()
    quantization: dict[Port, float] = field(default_factory=dict)

    @property
    def active(self) -> bool:
        return bool(self.delay > 0.0 and self.delayed) or bool(self.quantization)

    def steps(self, step: float) -> tuple[int, float]:
        """The delay as (whole steps m, fraction f of a step) at a step of ``step`` [s]."""
        if not self.delayed:
            return 0, 0.0
        ratio = self.delay / step
        whole = math.floor(ratio + WHOLE)
        fraction = ratio - whole
        return whole, 0.0 if fraction < WHOLE or fraction > 1.0 - WHOLE else fraction


def quantized(array, index: int, resolution: float) -> Callable[[float], float]:  # noqa: ANN001 - a ctypes array
    """The value of ``array[index]`` rounded to ``resolution``, at any time."""
    return lambda _t: resolution * round(array[index] / resolution)


class DelayLine:
    """The values a source output had at each communication point, read back ``delay`` later."""

    def __init__(self, array, index: int, initial: float, start: float, step: float, delay: float) -> None:  # noqa: ANN001
        self.array, self.index, self.initial = array, index, initial
        self.start, self.step, self.delay = start, step, delay
        self.history: list[float] = []

    def record(self, point: int) -> None:
        """The source's value at communication point ``point`` (they come in order, from 0)."""
        assert point == len(self.history), (point, len(self.history))
        self.history.append(self.array[self.index])

    def __call__(self, t: float) -> float:
        """The value that acts at ``t`` [s]: the one given at the last point no later than t - delay."""
        j = math.floor(round((t - self.start - self.delay) / self.step, 9))
        return self.initial if j < 0 else self.history[j]
