"""When and how a run steps: the settings of the execution and the integer time base they give."""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, replace

from .algorithms import ALGORITHMS

#: the names of the master's algorithms (:mod:`.algorithms`)
ALGORITHM_NAMES = tuple(ALGORITHMS)
#: the master's executors of a step's plan: the compiled loop (:mod:`.compiled`; the Python one
#: where no C compiler is found or the system moves Strings) or the Python reference (:mod:`.plan`)
EXECUTORS = ("compiled", "python")
#: the most communication steps a run may take (about an hour at 35 us per step)
MAX_STEPS = 10**8


@dataclass(frozen=True)
class Settings:
    """When and how a run steps: times in s. :meth:`problem` holds every rule they must meet."""

    start: float = 0.0
    stop: float = 10.0
    step: float = 1e-4
    output_interval: float | None = None  # None: every step
    algorithm: str = "gauss-seidel"  # or "jacobi"
    executor: str = "compiled"  # or "python"
    #: (component, its communication step [s]) for components that step at a multiple of ``step``
    rates: tuple[tuple[str, float], ...] = ()

    def problem(self) -> tuple[str, str] | None:
        """The first rule these settings break, as (field, reason), or None."""
        if self.algorithm not in ALGORITHMS:
            return "algorithm", f"must be one of {', '.join(ALGORITHM_NAMES)}, got {self.algorithm!r}"
        if self.executor not in EXECUTORS:
            return "executor", f"must be one of {', '.join(EXECUTORS)}, got {self.executor!r}"
        for name in ("start", "stop", "step"):
            if not math.isfinite(getattr(self, name)):
                return name, f"must be finite, got {getattr(self, name)}"
        if self.stop <= self.start:
            return "stop", f"must be after the start ({self.start:g} s), got {self.stop:g}"
        if not self.step > 0:
            return "step", f"must be > 0, got {self.step:g}"
        if self.step > self.stop - self.start:
            return "step", f"is longer than the run ({self.stop - self.start:g} s), got {self.step:g}"
        steps = (self.stop - self.start) / self.step
        if not steps <= MAX_STEPS:
            return "step", f"{self.step:g} s makes {steps:.3g} steps from start to stop; the limit is {MAX_STEPS:.0e}"
        interval = self.output_interval
        if interval is not None and not (math.isfinite(interval) and interval >= self.step):
            return "output_interval", f"must be >= step ({self.step:g} s), got {self.output_interval:g}"
        for name, rate in self.rates:
            if period_of(rate, self.step) is None:
                return f"rates.{name}", f"must be a whole multiple of the step ({self.step:g} s), got {rate!r}"
        return None

    @property
    def periods(self) -> dict[str, int]:
        """Component -> its period in base steps (the components of ``rates``; the others: 1)."""
        return {name: period_of(rate, self.step) or 1 for name, rate in self.rates}

    def with_step(self, step: float) -> Settings:
        """These settings with another step; an output interval finer than it is dropped (every step)."""
        interval = self.output_interval if self.output_interval is None or self.output_interval >= step else None
        return replace(self, step=step, output_interval=interval)

    @property
    def every(self) -> int:
        """Steps between recorded points: at least 1, at most one more than a run can have (an
        interval longer than the run records its start and end only; the count stays one that the
        compiled loop's 64-bit integers hold: 1e300 s wrapped to 0 there, a division by zero)."""
        if self.output_interval is None:
            return 1
        return max(1, min(round(self.output_interval / self.step), MAX_STEPS + 1))


def period_of(rate: float, step: float) -> int | None:
    """How many base steps ``step`` make a component's communication step ``rate`` [s] (to 1e-9
    relative), or None when it is not a whole multiple (or no positive finite number)."""
    if isinstance(rate, bool) or not isinstance(rate, int | float) or not (math.isfinite(rate) and rate > 0):
        return None
    period = round(rate / step)
    return period if period >= 1 and abs(period * step - rate) <= 1e-9 * rate else None


def communication_steps(settings: Settings) -> tuple[int, float]:
    """How many whole steps fit from start to stop, and the length of a last, shorter step that
    reaches stop exactly (0 when the span is a whole number of steps, to 1e-9 relative)."""
    span = settings.stop - settings.start
    whole = round(span / settings.step)
    if abs(whole * settings.step - span) <= 1e-9 * span:
        return whole, 0.0
    whole = math.floor(span / settings.step)
    return whole, span - whole * settings.step


class TimeBase:
    """The communication points of a run on an integer base: point k is ``start + k * step``
    (never a sum of steps, which would drift), the last one exactly ``stop``."""

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self.whole, self.last = communication_steps(settings)

    @property
    def steps(self) -> int:
        return self.whole + (self.last > 0.0)

    def span(self, k: int, period: int) -> float:
        """The length [s] of a step of ``period`` base steps from base step ``k``: ``period`` times
        the step, or less where it reaches the stop (period 1: the base step, as :meth:`points`)."""
        if k + period <= self.whole:
            return period * self.settings.step
        return (self.whole - k) * self.settings.step + self.last

    def point(self, k: int) -> float:
        """Communication point ``k`` [s]: the start of step k, the end of step k - 1."""
        return self.settings.start + k * self.settings.step if k <= self.whole else self.settings.stop

    def points(self, first: int = 0) -> Iterator[tuple[int, float, float, float, bool]]:
        """Each step k from ``first`` on as (k, its start t [s], its length h [s], its end t_next
        [s], whether t_next is a recorded point)."""
        start, step, whole, n = self.settings.start, self.settings.step, self.whole, self.steps
        every = self.settings.every
        for k in range(first, n):
            t_next = start + (k + 1) * step if k < whole else self.settings.stop
            yield k, start + k * step, step if k < whole else self.last, t_next, (k + 1) % every == 0 or k + 1 == n
