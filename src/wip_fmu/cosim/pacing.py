"""A run paced to the wall clock: each communication point t [s] is reached no earlier than
``(t - start) / speed`` seconds of wall time after the run's first step began, and how late or
early each point came is recorded. Pacing only waits: it changes no value the run computes.

A point is late when the steps before it took longer than the wall time they were given; its
lateness is the wall time past its due time when it was reached. The waits sleep until half a
millisecond before the due time, then spin, yielding the processor at each turn (a sleep of the
operating system overshoots by tens of microseconds: a step at 0.1 ms would then always be late).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from ..errors import RunError

#: how long before a point's due time the wait stops sleeping and spins [s]
SPIN = 5e-4
#: the longest single sleep of a wait [s]: between two, a stop asked for ends the wait
WAKE = 0.05
#: the lateness histogram's bin [s] and its number of bins (1 s; later points are kept exactly)
BIN, BINS = 1e-5, 100_000
#: the longest run a pacer paces, in wall time [s] (about 32 years: the clock's and sleep's range)
MAX_WALL = 1e9


class StopRequested(RunError):  # noqa: N818 - a request, not an error
    """A paced run asked to stop at a communication point (a signal noted): the master keeps the
    results so far (status "interrupted"); it never leaves the master."""

    def __init__(self, reason: str, time: float) -> None:
        super().__init__(reason)
        self.reason, self.time = reason, time


@dataclass
class Pacer:
    """Waits at each communication point until its due time at ``speed`` simulated seconds per
    wall second; ``behind(t, lateness)`` is called once, the first time a point is later than
    ``max(10 ms, one step of wall time)`` (the run cannot keep up); ``stop()`` gives a reason to end
    the run at this point (None: go on). ``clock`` and ``sleep`` are time's, or a test's."""

    speed: float = 1.0
    behind: Callable[[float, float], None] | None = None
    stop: Callable[[], str | None] | None = None
    clock: Callable[[], float] = time.perf_counter
    sleep: Callable[[float], None] = time.sleep
    points: int = 0
    late: int = 0
    max_lateness: float = 0.0
    slack: float = 0.0  # summed over the points that came early [s]
    _histogram: list[int] = field(default_factory=lambda: [0] * BINS)
    _tail: list[float] = field(default_factory=list)  # the lateness of points BINS * BIN or later [s]
    _start: tuple[float, float] | None = None  # (simulated start [s], wall clock then [s])
    _told: bool = False

    def begin(self, t0: float, step: float) -> None:
        """The run's first step starts now, at simulated time ``t0`` [s], steps of ``step`` [s]."""
        self._start = (t0, self.clock())
        self._step_wall = step / self.speed

    def __call__(self, t: float) -> None:
        """Communication point ``t`` [s] is reached: wait until it is due (StopRequested to end here)."""
        assert self._start is not None, "begin() first"
        t0, wall0 = self._start
        due = wall0 + (t - t0) / self.speed
        now = self.clock()
        lateness = now - due
        self.points += 1
        if lateness > 0.0:
            self.late += 1
            self.max_lateness = max(self.max_lateness, lateness)
            if lateness < BINS * BIN:
                self._histogram[int(lateness / BIN)] += 1
            else:
                self._tail.append(lateness)
            if not self._told and self.behind is not None and lateness > max(0.01, self._step_wall):
                self._told = True
                self.behind(t, lateness)
        else:
            self._histogram[0] += 1
            self.slack -= lateness
            while due - now > SPIN:
                self.sleep(min(due - now - SPIN, WAKE))
                self._stop_if_asked(t)
                now = self.clock()
            while now < due:  # spin, yielding the processor at each turn
                self.sleep(0.0)
                now = self.clock()
        self._stop_if_asked(t)

    def _stop_if_asked(self, t: float) -> None:
        if self.stop is not None:
            reason = self.stop()
            if reason is not None:
                raise StopRequested(reason, t)

    def quantile(self, q: float) -> float:
        """The ``q`` quantile of the points' lateness [s] (0 for those on time), to a bin's width
        below BINS * BIN and exactly above it."""
        rank, seen = math.ceil(q * self.points), 0
        for index, count in enumerate(self._histogram):
            seen += count
            if seen >= rank and count:
                return 0.0 if index == 0 else (index + 1) * BIN
        tail = sorted(self._tail)
        return tail[min(len(tail) - 1, max(0, rank - seen - 1))] if tail else self.max_lateness

    def statistics(self) -> dict[str, float | int]:
        """What summary.json records: the points paced, how many came late, the largest and the
        99th-percentile lateness [s], and the mean slack of those that came early [s]."""
        early = self.points - self.late
        return {
            "speed": self.speed,
            "points": self.points,
            "late": self.late,
            "max_lateness": self.max_lateness,
            "p99_lateness": min(self.quantile(0.99), self.max_lateness),
            "mean_slack": self.slack / early if early else 0.0,
        }
