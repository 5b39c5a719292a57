"""What a checked scenario file holds: frozen specs, before any FMU is involved."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from ..cosim.settings import Settings
from ..cosim.system import Port
from ..cosim.values import Value
from ..model import disturbances as dist
from .reader import ScenarioError

#: the sections of every scenario file (a template adds its own: :attr:`Template.tables`)
SECTIONS = ("description", "simulation", "system", "timing", "disturbance", "event", "expect")


@dataclass(frozen=True)
class TimingSpec:
    """The scenario's [timing]: the controller's computation ``delay`` [s], per measured plant
    output (``component.variable``) its ``quantization`` resolution (checked: > 0, finite), and the
    bound ``jitter`` [s] of the sampling instants' offsets, drawn from ``seed``."""

    delay: float = 0.0
    quantization: tuple[tuple[str, float, str], ...] = ()  # (port, resolution, the file's key)
    jitter: float = 0.0
    seed: int = 0


@dataclass(frozen=True)
class StartValue:
    """A value set before initialization; ``key`` is where the scenario file gave it."""

    component: str
    variable: str
    value: Value  # checked against the variable's type at binding
    key: str


@dataclass(frozen=True)
class DisturbanceSpec:
    """One disturbance component on an input port; ``gravity_fraction`` amplitudes are resolved at binding."""

    port: Port
    component: dist.Component | None
    key: str
    gravity_fraction: float | None = None
    sine: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class EventSpec:
    time: float
    port: Port
    value: Value  # checked against the variable's type at binding
    duration: float | None
    key: str


@dataclass(frozen=True)
class Expectation:
    """A check on the run: ``falls`` (True or False), or bounds on one recorded column over a window."""

    key: str
    falls: bool | None = None
    variable: str | None = None
    after: float | None = None
    before: float | None = None
    max_abs: float | None = None
    max: float | None = None
    min: float | None = None

    def __str__(self) -> str:
        if self.falls is not None:
            return "falls" if self.falls else "does not fall"
        window = []
        if self.after is not None:
            window.append(f"t >= {self.after:g} s")
        if self.before is not None:
            window.append(f"t <= {self.before:g} s")
        bounds = []
        if self.max_abs is not None:
            bounds.append(f"|{self.variable}| <= {self.max_abs:g}")
        if self.min is not None:
            bounds.append(f"{self.variable} >= {self.min:g}")
        if self.max is not None:
            bounds.append(f"{self.variable} <= {self.max:g}")
        return " and ".join(bounds) + (f" for {' and '.join(window)}" if window else "")


@dataclass(frozen=True)
class Scenario:
    """A scenario file, checked: what to simulate, with what, and what to expect."""

    path: Path
    description: str
    settings: Settings
    fmus: dict[str, Path]  # component -> FMU file given in the scenario (others: the built ones)
    added: tuple[str, ...]
    connect: tuple[str, ...]
    disconnect: tuple[str, ...]
    start_values: tuple[StartValue, ...]
    disturbances: tuple[DisturbanceSpec, ...]
    events: tuple[EventSpec, ...]
    expectations: tuple[Expectation, ...]
    document: dict[str, Any]  # the TOML as read, for the summary
    template: str = "tsmc"  # the system template ([system] controller): see wip_fmu.systems
    design: Any = None  # the template's design table as read (the LQR's (Q diagonal, R)), or None
    files: tuple[Path, ...] = ()  # every file the scenario names (FMUs, tables), as named
    fmi: int = 2  # the FMI version of the built FMUs it runs on ([system] fmi); its own FMUs may differ
    timing: TimingSpec = TimingSpec()  # [timing]: see wip_fmu.cosim.timing
    #: the keys the command line set (``--set KEY=VALUE``), in order: part of what the scenario is
    overrides: tuple[tuple[str, Any], ...] = ()

    @property
    def name(self) -> str:
        return self.path.stem

    def with_settings(
        self, step: float | None = None, stop: float | None = None, output_interval: float | None = None
    ) -> Scenario:
        """The scenario with a communication step, stop time or output interval from the command
        line (an output interval finer than a new step is dropped, unless one is given)."""
        settings = self.settings
        if step is not None:
            settings = settings.with_step(step)
        if stop is not None:
            settings = replace(settings, stop=stop)
        if output_interval is not None:
            settings = replace(settings, output_interval=output_interval)
        problem = settings.problem()
        if problem is not None and problem[0].startswith("rates.") and step is not None:
            raise ScenarioError(f"--step {step:g}: system.{problem[0]} {problem[1].replace('the step', 'this step')}")
        if problem is not None:
            given = {"step": step, "stop": stop, "output_interval": output_interval}
            field = (
                problem[0] if given.get(problem[0]) is not None else next(k for k, v in given.items() if v is not None)
            )
            raise ScenarioError(f"--{field.replace('_', '-')}: {problem[1]}")
        return replace(self, settings=settings)
