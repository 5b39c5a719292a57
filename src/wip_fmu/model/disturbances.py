"""External disturbance torques tau_ex(t) [N.m]: the kinds a scenario sums.

Each kind is a frozen dataclass with ``value(t)``; every one is a function of time alone, so
a run does not depend on the communication step, and the standard library suffices (this
module can be bundled into an FMU). Times in s, torques in N.m, frequencies in Hz unless said.
"""

from __future__ import annotations

import bisect
import math
import random
from dataclasses import dataclass, field, fields


@dataclass(frozen=True)
class Sine:
    """offset + amplitude sin(omega t + phase), omega [rad/s]; eq. (32) is amplitude m_b g l / 3,
    omega 2, phase pi/2."""

    amplitude: float
    omega: float
    phase: float = 0.0
    offset: float = 0.0

    def value_at(self, t: float) -> float:
        return self.offset + self.amplitude * math.sin(self.omega * t + self.phase)

    @property
    def highest_frequency(self) -> float:
        """[Hz]"""
        return abs(self.omega) / (2.0 * math.pi)


@dataclass(frozen=True)
class Step:
    """0 before ``time``, ``value`` from ``time`` on."""

    time: float
    value: float

    def value_at(self, t: float) -> float:
        return self.value if t >= self.time else 0.0


@dataclass(frozen=True)
class Pulse:
    """``value`` for ``start <= t < start + duration``, else 0 (a rider's push)."""

    start: float
    duration: float
    value: float

    def value_at(self, t: float) -> float:
        return self.value if self.start <= t < self.start + self.duration else 0.0


@dataclass(frozen=True)
class Ramp:
    """0 before ``start``, then rising at ``slope`` [N.m/s] until ``end`` (if given), held after."""

    start: float
    slope: float
    end: float | None = None

    def value_at(self, t: float) -> float:
        if t <= self.start:
            return 0.0
        return self.slope * ((t if self.end is None else min(t, self.end)) - self.start)


@dataclass(frozen=True)
class Chirp:
    """amplitude sin(2 pi (f0 tau + (f1 - f0) tau^2 / (2 duration))), tau = t - start, for
    0 <= tau <= duration (linear sweep from f0 to f1 [Hz]), else 0."""

    amplitude: float
    f0: float
    f1: float
    start: float
    duration: float

    def value_at(self, t: float) -> float:
        tau = t - self.start
        if tau < 0.0 or tau > self.duration:
            return 0.0
        phase = self.f0 * tau + (self.f1 - self.f0) * tau * tau / (2.0 * self.duration)
        return self.amplitude * math.sin(2.0 * math.pi * phase)

    @property
    def highest_frequency(self) -> float:
        """[Hz]"""
        return max(abs(self.f0), abs(self.f1))


@dataclass(frozen=True)
class Noise:
    """Band-limited noise: a random-phase multisine of ``lines`` equal lines at k * bandwidth / lines
    [Hz], k = 1..lines, with phases drawn from ``random.Random(seed)``.

    Exactly band-limited, of standard deviation ``std`` [N.m] over its period lines / bandwidth,
    close to Gaussian for many lines (central limit), the same on every platform and Python version
    (the Mersenne Twister's ``random()`` is), and a function of t alone.
    """

    std: float
    bandwidth: float
    seed: int
    lines: int = 64
    _phases: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        rng = random.Random(self.seed)
        object.__setattr__(self, "_phases", tuple(2.0 * math.pi * rng.random() for _ in range(self.lines)))

    def value_at(self, t: float) -> float:
        amplitude = self.std * math.sqrt(2.0 / self.lines)
        step = 2.0 * math.pi * self.bandwidth / self.lines
        return amplitude * sum(math.cos(k * step * t + p) for k, p in enumerate(self._phases, start=1))

    @property
    def highest_frequency(self) -> float:
        """[Hz]: its highest line"""
        return abs(self.bandwidth)


@dataclass(frozen=True)
class Table:
    """Linear interpolation in a (time, value) table, the end values held outside it; a time
    given twice is a step (the later value holds from that time on)."""

    times: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.times) != len(self.values) or not self.times:
            raise ValueError("a table needs as many values as times, and at least one")
        if any(b < a for a, b in zip(self.times, self.times[1:])):
            raise ValueError("table times must not decrease")

    def value_at(self, t: float) -> float:
        times, values = self.times, self.values
        i = bisect.bisect_right(times, t)
        if i == 0:
            return values[0]
        if i == len(times):
            return values[-1]
        t0, t1 = times[i - 1], times[i]
        return values[i - 1] + (values[i] - values[i - 1]) * (t - t0) / (t1 - t0)


Component = Sine | Step | Pulse | Ramp | Chirp | Noise | Table


def unresolved(component: object, step: float) -> str | None:
    """Why a run whose communication step is ``step`` [s] cannot resolve ``component`` (a sine, a
    chirp, a noise): its highest frequency at or above the step's Nyquist frequency 1 / (2 step),
    where the samples a run takes alias it to another signal. None when it can."""
    frequency = getattr(component, "highest_frequency", 0.0)
    nyquist = 0.5 / step
    if frequency < nyquist:
        return None
    return (
        f"{frequency:.6g} Hz is at or above the Nyquist frequency of the {step:g} s step ({nyquist:.6g} Hz): "
        "no step of the run can resolve it (a smaller step, or a lower frequency)"
    )


@dataclass(frozen=True)
class Sum:
    """tau_ex(t) [N.m]: the sum of the components (0 with none)."""

    components: tuple[Component, ...] = ()

    def __call__(self, t: float) -> float:
        total = 0.0
        for component in self.components:
            total += component.value_at(t)
        return total


KINDS: dict[str, type] = {
    "sine": Sine,
    "step": Step,
    "pulse": Pulse,
    "ramp": Ramp,
    "chirp": Chirp,
    "noise": Noise,
    "table": Table,
}


def to_data(total: Sum) -> list[dict[str, object]]:
    """The components as plain data (JSON): ``kind`` and the fields that define each."""
    names = {cls: kind for kind, cls in KINDS.items()}
    return [
        {"kind": names[type(c)], **{f.name: getattr(c, f.name) for f in fields(c) if f.init}} for c in total.components
    ]


def from_data(data: list[dict[str, object]]) -> Sum:
    """The inverse of :func:`to_data`."""
    components = []
    for entry in data:
        values = {k: tuple(v) if isinstance(v, list) else v for k, v in entry.items() if k != "kind"}
        components.append(KINDS[str(entry["kind"])](**values))
    return Sum(tuple(components))
