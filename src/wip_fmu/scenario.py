"""Scenario files: TOML in, a validated frozen :class:`Scenario` out, then bound to FMUs as a :class:`Setup`.

Every mistake is a :class:`ScenarioError` of one line, ``FILE: key: reason``. Loading checks the
file alone (keys, types, ranges, the CSV tables); binding checks it against the FMUs' model
descriptions (components, variables, causality, variability). Nothing runs before both pass.
The keys are documented in ``scenarios/README.md``.
"""

from __future__ import annotations

import copy
import csv
import math
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .cosim.master import Event, Settings
from .cosim.system import Component, Connection, Interface, Port, System, SystemConfigError
from .model import disturbances as dist
from .wip_system import CONNECTIONS, DEFAULT_FMUS, LQR_CONNECTIONS, LQR_FMUS

#: [initial] key -> the plant parameter it sets
INITIAL_KEYS = {"theta_w": "theta_w_0", "theta_b": "theta_b_0", "omega_w": "omega_w_0", "omega_b": "omega_b_0"}
#: [nominal] key -> the observer's and controller's parameter it sets
NOMINAL_KEYS = {k: f"{k}_hat" for k in ("m_b", "m_w", "I_b", "I_w", "l", "r")} | {"g": "g"}
NOMINAL_TARGETS = ("observer", "controller")
SECTIONS = ("description", "simulation", "system", "initial", "nominal", "lqr", "disturbance", "event", "expect")
CONTROLLERS = ("tsmc", "lqr")
ALGORITHMS = ("gauss-seidel", "jacobi")


class ScenarioError(ValueError):
    """A scenario that cannot be run as written: one line naming the file, the key and the reason."""


_MISSING: Any = object()


class TomlTable:
    """One TOML table and its dotted path: typed reads, then :meth:`done` rejects what is left."""

    def __init__(self, file: Path, data: dict[str, Any], where: str) -> None:
        self.file, self.data, self.where = file, dict(data), where
        self.known: list[str] = []

    def key(self, name: str) -> str:
        return f"{self.where}.{name}" if self.where else name

    def error(self, name: str | None, reason: str) -> ScenarioError:
        return ScenarioError(f"{self.file}: {self.key(name) if name else self.where}: {reason}")

    def raw(self, name: str, default: Any) -> Any:
        """The value as written (no type check), or ``default``; missing and required is an error."""
        self.known.append(name)
        if name not in self.data:
            if default is _MISSING:
                raise self.error(name, "missing value")
            return default
        return self.data.pop(name)

    def has(self, name: str) -> bool:
        return name in self.data

    def number(self, name: str, default: Any = _MISSING, minimum: float | None = None, above: bool = False) -> Any:
        value = self.raw(name, default)
        if value is default:
            return value
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(name, f"must be a number, got {_show(value)}")
        value = float(value)
        if not math.isfinite(value):
            raise self.error(name, f"must be finite, got {value}")
        if minimum is not None and (value <= minimum if above else value < minimum):
            raise self.error(name, f"must be {'>' if above else '>='} {minimum:g}, got {value:g}")
        return value

    def integer(self, name: str, default: Any = _MISSING, minimum: int | None = None) -> Any:
        value = self.raw(name, default)
        if value is default:
            return value
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(name, f"must be an integer, got {_show(value)}")
        if minimum is not None and value < minimum:
            raise self.error(name, f"must be >= {minimum}, got {value}")
        return value

    def string(self, name: str, default: Any = _MISSING, choices: tuple[str, ...] | None = None) -> Any:
        value = self.raw(name, default)
        if value is default:
            return value
        if not isinstance(value, str):
            raise self.error(name, f"must be a string, got {_show(value)}")
        if choices is not None and value not in choices:
            raise self.error(name, f"must be one of {', '.join(choices)}, got '{value}'")
        return value

    def boolean(self, name: str, default: Any = _MISSING) -> Any:
        value = self.raw(name, default)
        if value is not default and not isinstance(value, bool):
            raise self.error(name, f"must be true or false, got {_show(value)}")
        return value

    def strings(self, name: str) -> tuple[str, ...]:
        value = self.raw(name, [])
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise self.error(name, f"must be a list of strings, got {_show(value)}")
        return tuple(value)

    def table(self, name: str) -> TomlTable:
        value = self.raw(name, {})
        if not isinstance(value, dict):
            raise self.error(name, f"must be a table, got {_show(value)}")
        return TomlTable(self.file, value, self.key(name))

    def tables(self, name: str) -> list[TomlTable]:
        value = self.raw(name, [])
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise self.error(name, f"must be an array of tables ([[{name}]]), got {_show(value)}")
        return [TomlTable(self.file, v, f"{self.key(name)}[{i + 1}]") for i, v in enumerate(value)]

    def rest(self) -> dict[str, Any]:
        """The keys not read yet (and forget them)."""
        rest, self.data = self.data, {}
        return rest

    def done(self) -> None:
        for name in self.data:
            expected = f" (expected: {', '.join(self.known)})" if self.known else ""
            raise self.error(name, f"unknown key{expected}")


def _show(value: Any) -> str:
    kind = {bool: "a boolean", str: "a string", list: "a list", dict: "a table"}.get(type(value))
    return f"{kind} {value!r}" if kind and not isinstance(value, list | dict) else kind or repr(value)


@dataclass(frozen=True)
class StartValue:
    """A value set before initialization; ``key`` is where the scenario file gave it."""

    component: str
    variable: str
    value: float | bool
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
    value: float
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
    controller: str = "tsmc"  # or "lqr": WipLqr in the controller's place
    lqr_weights: tuple[tuple[float, ...], float] | None = None  # (Q diagonal, R) of [lqr]

    @property
    def name(self) -> str:
        return self.path.stem

    def with_settings(self, step: float | None = None, stop: float | None = None) -> Scenario:
        """The scenario with a communication step or stop time from the command line."""
        settings = self.settings
        if step is not None:
            if not (math.isfinite(step) and step > 0):
                raise ScenarioError(f"--step: must be > 0, got {step:g}")
            settings = replace(settings, step=step)
            if settings.output_interval is not None and settings.output_interval < step:
                settings = replace(settings, output_interval=None)
        if stop is not None:
            if not (math.isfinite(stop) and stop > settings.start):
                raise ScenarioError(f"--stop: must be after the start time {settings.start:g} s, got {stop:g}")
            settings = replace(settings, stop=stop)
        return replace(self, settings=settings)


def read_description(path: Path) -> str:
    """The scenario's one-line ``description`` ('' when the file has none or cannot be read)."""
    try:
        with open(path, "rb") as file:
            description = tomllib.load(file).get("description", "")
    except (OSError, tomllib.TOMLDecodeError):
        return ""
    return description if isinstance(description, str) else ""


def read_toml(path: Path, kind: str = "scenario") -> dict[str, Any]:
    """The TOML document of a ``kind`` file; a missing, unreadable or invalid file is a ScenarioError."""
    try:
        with open(path, "rb") as file:
            return tomllib.load(file)
    except FileNotFoundError:
        raise ScenarioError(f"{path}: no such {kind} file") from None
    except OSError as error:
        raise ScenarioError(f"{path}: cannot read: {error.strerror}") from None
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(f"{path}: not valid TOML: {error}") from None


def load(path: str | Path) -> Scenario:
    """Read and check a scenario file (without the FMUs: see :func:`bind`)."""
    return from_document(read_toml(Path(path)), Path(path))


def from_document(document: dict[str, Any], path: Path) -> Scenario:
    """Check a scenario given as the TOML document of ``path`` (relative files are found from there)."""
    document = copy.deepcopy(document)
    top = TomlTable(path, document, "")
    description = top.string("description", "")
    settings = _settings(top.table("simulation"))

    system = top.table("system")
    fmus = {name: _fmu_path(system, "fmus", name, value) for name, value in system.table("fmus").rest().items()}
    added = tuple(name for name in fmus if name not in DEFAULT_FMUS)
    for name in added:
        if name in SECTIONS or not name.isidentifier():
            raise system.error(f"fmus.{name}", "a component name must be an identifier and not a section name")
    controller = system.string("controller", "tsmc", CONTROLLERS)
    connect = system.strings("connect")
    disconnect = system.strings("disconnect")
    for key, texts in (("connect", connect), ("disconnect", disconnect)):
        for text in texts:
            try:
                Connection.parse(text)
            except SystemConfigError as error:
                raise system.error(key, str(error)) from None
    system.done()

    start_values: list[StartValue] = []
    initial = top.table("initial")
    for key, parameter in INITIAL_KEYS.items():
        value = initial.number(key, None)
        if key == "theta_b" and value is not None and abs(value) >= math.pi / 2:
            raise initial.error(key, "the body starts on the ground: need |theta_b| < pi/2 rad")
        if value is not None:
            start_values.append(StartValue("plant", parameter, value, initial.key(key)))
    initial.done()
    nominal = top.table("nominal")
    for key, parameter in NOMINAL_KEYS.items():
        value = nominal.number(key, None, minimum=0.0, above=True)
        if value is not None:
            start_values += [StartValue(c, parameter, value, nominal.key(key)) for c in NOMINAL_TARGETS]
    nominal.done()

    lqr = top.table("lqr")
    lqr_weights = _lqr_weights(lqr) if lqr.data else None
    if lqr_weights is not None and controller != "lqr":
        raise lqr.error(None, 'weights for an LQR, but [system] controller is not "lqr"')
    disturbances = tuple(_disturbance(t) for t in top.tables("disturbance"))
    events = tuple(_event(t, settings) for t in top.tables("event"))
    expectations = tuple(_expectation(t) for t in top.tables("expect"))
    components = set(DEFAULT_FMUS) | set(added)
    for name in list(top.data):
        if name not in components:
            continue
        section = top.table(name)
        for variable in list(section.data):
            if isinstance(section.data[variable], bool):
                value = section.boolean(variable)
            elif isinstance(section.data[variable], int | float):
                value = section.number(variable)
            else:
                raise section.error(variable, f"must be a number or a boolean, got {_show(section.data[variable])}")
            start_values.append(StartValue(name, variable, value, section.key(variable)))
    for name in top.data:
        expected = ", ".join([*SECTIONS, *sorted(components)])
        raise ScenarioError(f"{path}: {name}: unknown key (expected: {expected})")
    return Scenario(
        path,
        description,
        settings,
        fmus,
        added,
        connect,
        disconnect,
        tuple(start_values),
        disturbances,
        events,
        expectations,
        document,
        controller,
        lqr_weights,
    )


def _lqr_weights(table: TomlTable) -> tuple[tuple[float, ...], float]:
    from .lqr import Q_DEFAULT, R_DEFAULT

    q = table.raw("q", list(Q_DEFAULT))
    if not (
        isinstance(q, list)
        and len(q) == 4
        and all(isinstance(v, int | float) and not isinstance(v, bool) and v >= 0 for v in q)
    ):
        raise table.error("q", "must be four numbers >= 0: the weights of theta_w, theta_b, omega_w, omega_b")
    r = table.number("r", R_DEFAULT, minimum=0.0, above=True)
    table.done()
    return tuple(float(v) for v in q), r


def _settings(table: TomlTable) -> Settings:
    defaults = Settings()
    start = table.number("start", defaults.start)
    stop = table.number("stop", defaults.stop)
    step = table.number("step", defaults.step, minimum=0.0, above=True)
    interval = table.number("output_interval", None, minimum=0.0, above=True)
    algorithm = table.string("algorithm", defaults.algorithm, ALGORITHMS)
    table.done()
    if stop <= start:
        raise table.error("stop", f"must be after start ({start:g} s), got {stop:g}")
    if step > stop - start:
        raise table.error("step", f"is longer than the run ({stop - start:g} s), got {step:g}")
    if interval is not None and interval < step:
        raise table.error("output_interval", f"must be >= step ({step:g} s), got {interval:g}")
    return Settings(start, stop, step, interval, algorithm)


def _fmu_path(table: TomlTable, key: str, name: str, value: Any) -> Path:
    if not isinstance(value, str):
        raise table.error(f"{key}.{name}", f"must be the path of an FMU, got {_show(value)}")
    path = (table.file.parent / value).resolve()
    if not path.is_file():
        raise table.error(f"{key}.{name}", f"FMU file {path} not found")
    return path


def _port(table: TomlTable, name: str, default: Any = _MISSING) -> Port:
    text = table.string(name, default)
    try:
        return Port.parse(text)
    except SystemConfigError as error:
        raise table.error(name, str(error)) from None


def _disturbance(table: TomlTable) -> DisturbanceSpec:
    kinds = ("sine", "step", "pulse", "ramp", "chirp", "noise", "table")
    kind = table.string("kind", choices=kinds)
    port = _port(table, "input", "plant.tau_ex")
    component: dist.Component | None = None
    gravity_fraction = None
    if kind == "sine":
        if table.has("amplitude") == table.has("gravity_fraction"):
            raise table.error(None, "give one of amplitude [N.m] and gravity_fraction (of the plant's m_b g l)")
        if table.has("omega") == table.has("frequency"):
            raise table.error(None, "give one of omega [rad/s] and frequency [Hz]")
        amplitude = table.number("amplitude", None)
        gravity_fraction = table.number("gravity_fraction", None)
        omega = table.number("omega", None, minimum=0.0)
        frequency = table.number("frequency", None, minimum=0.0)
        sine = {
            "omega": omega if omega is not None else 2.0 * math.pi * frequency,
            "phase": table.number("phase", 0.0),
            "offset": table.number("offset", 0.0),
        }
        table.done()
        if amplitude is None:
            return DisturbanceSpec(port, None, table.where, gravity_fraction, sine)
        component = dist.Sine(amplitude, **sine)
    elif kind == "step":
        component = dist.Step(table.number("time"), table.number("value"))
    elif kind == "pulse":
        component = dist.Pulse(
            table.number("start"), table.number("duration", minimum=0.0, above=True), table.number("value")
        )
    elif kind == "ramp":
        start = table.number("start")
        slope = table.number("slope")
        end = table.number("end", None)
        if end is not None and end <= start:
            raise table.error("end", f"must be after start ({start:g} s), got {end:g}")
        component = dist.Ramp(start, slope, end)
    elif kind == "chirp":
        component = dist.Chirp(
            table.number("amplitude"),
            table.number("f0", minimum=0.0),
            table.number("f1", minimum=0.0),
            table.number("start", 0.0),
            table.number("duration", minimum=0.0, above=True),
        )
    elif kind == "noise":
        component = dist.Noise(
            table.number("std", minimum=0.0),
            table.number("bandwidth", minimum=0.0, above=True),
            table.integer("seed"),
            table.integer("lines", 64, minimum=1),
        )
    else:
        component = _csv_table(table, table.string("file"), table.string("column", None))
    table.done()
    return DisturbanceSpec(port, component, table.where)


def _csv_table(table: TomlTable, name: str, column: str | None) -> dist.Table:
    """A table disturbance from a CSV file: a header row, time [s] in the first column."""
    path = (table.file.parent / name).resolve()
    where = f"{table.file}: {table.key('file')}"
    try:
        with open(path, newline="") as file:
            rows = list(csv.reader(file))
    except FileNotFoundError:
        raise ScenarioError(f"{where}: CSV file {path} not found") from None
    except (OSError, UnicodeDecodeError) as error:
        raise ScenarioError(f"{where}: cannot read {path}: {error}") from None
    if len(rows) < 2:
        raise ScenarioError(f"{where}: {path} needs a header row and at least one data row")
    header = [h.strip() for h in rows[0]]
    if column is None:
        if len(header) < 2:
            raise ScenarioError(f"{where}: {path} needs a time column and a value column")
        index = 1
    elif column in header[1:]:
        index = header.index(column)
    else:
        raise ScenarioError(f"{table.file}: {table.key('column')}: {path} has no column '{column}'")
    times, values = [], []
    for line, row in enumerate(rows[1:], start=2):
        if not row:
            continue
        try:
            times.append(float(row[0]))
            values.append(float(row[index]))
        except (ValueError, IndexError):
            raise ScenarioError(f"{where}: {path}, line {line}: not a number in column 1 or {index + 1}") from None
        if not (math.isfinite(times[-1]) and math.isfinite(values[-1])):
            raise ScenarioError(f"{where}: {path}, line {line}: values must be finite")
    try:
        return dist.Table(tuple(times), tuple(values))
    except ValueError as error:
        raise ScenarioError(f"{where}: {path}: {error}") from None


def _event(table: TomlTable, settings: Settings) -> EventSpec:
    time = table.number("time")
    if not settings.start <= time < settings.stop:
        raise table.error("time", f"must be in the run [{settings.start:g}, {settings.stop:g}) s, got {time:g}")
    port = _port(table, "set")
    value = table.number("value")
    duration = table.number("duration", None, minimum=0.0, above=True)
    table.done()
    return EventSpec(time, port, value, duration, table.where)


def _expectation(table: TomlTable) -> Expectation:
    if table.has("falls"):
        falls = table.boolean("falls")
        table.done()
        return Expectation(table.where, falls=falls)
    variable = table.string("variable")
    expectation = Expectation(
        table.where,
        variable=variable,
        after=table.number("after", None),
        before=table.number("before", None),
        max_abs=table.number("max_abs", None, minimum=0.0),
        max=table.number("max", None),
        min=table.number("min", None),
    )
    table.done()
    if expectation.max_abs is None and expectation.max is None and expectation.min is None:
        raise table.error(None, "give at least one of max_abs, max, min (or falls = true/false instead)")
    if expectation.after is not None and expectation.before is not None and expectation.before < expectation.after:
        raise table.error("before", f"must be >= after ({expectation.after:g} s)")
    return expectation


@dataclass
class Setup:
    """A scenario bound to FMUs: everything the master needs, checked."""

    scenario: Scenario
    system: System
    settings: Settings
    sources: dict[str, Callable[[float], float]]
    events: list[Event]

    def parameters(self, component: str) -> dict[str, float | bool]:
        """The component's parameter values for this run: the FMU's start values and the scenario's."""
        info = self.system.interfaces[component].variables
        values = {name: v.start_value() for name, v in info.items() if v.causality == "parameter"}
        values.update(next(c for c in self.system.components if c.name == component).start_values)
        return values


def _lqr_start_values(scenario: Scenario, given: list[StartValue]) -> list[StartValue]:
    """With the LQR as controller: [nominal] goes to the observer and to the gains (scipy's Riccati
    solver, ``wip_fmu.lqr``), which become the controller's k1..k4 unless [controller] gives them."""
    from dataclasses import replace as replaced

    from .lqr import Q_DEFAULT, R_DEFAULT, gains
    from .model.parameters import NOMINAL_BODY

    nominal = {s.variable: s.value for s in given if s.component == "controller" and s.key.startswith("nominal.")}
    kept = [s for s in given if not (s.component == "controller" and s.key.startswith("nominal."))]
    body = replaced(NOMINAL_BODY, **{name.removesuffix("_hat"): float(v) for name, v in nominal.items()})
    q, r = scenario.lqr_weights or (Q_DEFAULT, R_DEFAULT)
    try:
        k = gains(body, q, r)
    except (ValueError, np.linalg.LinAlgError) as error:
        raise ScenarioError(f"{scenario.path}: lqr: no LQR for these weights: {error}") from None
    explicit = {s.variable for s in kept if s.component == "controller"}
    for i, value in enumerate(k, start=1):
        if f"k{i}" not in explicit:
            kept.append(StartValue("controller", f"k{i}", value, f"lqr (k{i} from the Riccati equation)"))
    return kept


def bind(scenario: Scenario, fmu_dir: Path) -> Setup:
    """Check ``scenario`` against the FMUs (those it names, the others from ``fmu_dir``) and build the system."""
    file = scenario.path
    defaults = LQR_FMUS if scenario.controller == "lqr" else DEFAULT_FMUS
    names = [*defaults, *scenario.added]
    fmus = {name: scenario.fmus.get(name, Path(fmu_dir) / defaults.get(name, "")) for name in names}
    for name, fmu in fmus.items():
        if not fmu.is_file():
            raise ScenarioError(f"{file}: system: FMU of '{name}' not found: {fmu} (run `wip-fmu build`)")
    try:
        interfaces = {name: Interface.read(fmu) for name, fmu in fmus.items()}
    except Exception as error:  # fmpy raises several kinds on a broken FMU
        raise ScenarioError(f"{file}: system: cannot read a model description: {error}") from None

    def check(key: str, port: Port, need: str) -> None:
        if port.component not in interfaces:
            raise ScenarioError(f"{file}: {key}: unknown component '{port.component}' (have: {', '.join(names)})")
        info = interfaces[port.component].variables.get(port.variable)
        model = interfaces[port.component].model_name
        if info is None:
            raise ScenarioError(f"{file}: {key}: {model} ('{port.component}') has no variable '{port.variable}'")
        if need == "settable" and not info.settable:
            raise ScenarioError(f"{file}: {key}: {port} is an {info.causality}, not a parameter or an input")
        if need == "changeable" and not info.changeable:
            kind = f"a {info.variability} {info.causality}"
            raise ScenarioError(f"{file}: {key}: {port} is {kind}: events change inputs and tunable parameters")
        if need == "input" and info.causality != "input":
            raise ScenarioError(f"{file}: {key}: {port} is an {info.causality}, not an input")

    start_values: dict[str, dict[str, float | bool]] = {name: {} for name in names}
    given = list(scenario.start_values)
    if scenario.controller == "lqr":
        given = _lqr_start_values(scenario, given)
    for start in given:
        port = Port(start.component, start.variable)
        check(start.key, port, "settable")
        kind = interfaces[start.component].variables[start.variable].type
        if (kind == "Boolean") != isinstance(start.value, bool):
            raise ScenarioError(f"{file}: {start.key}: {port} is a {kind}, got {start.value!r}")
        start_values[start.component][start.variable] = start.value

    connections = list(LQR_CONNECTIONS if scenario.controller == "lqr" else CONNECTIONS)
    for text in scenario.disconnect:
        wanted = Connection.parse(text)
        kept = [c for c in connections if Connection.parse(c) != wanted]
        if len(kept) == len(connections):
            raise ScenarioError(f"{file}: system.disconnect: '{text}' is not one of the default connections")
        connections = kept
    connections += scenario.connect
    try:
        system = System(
            [Component(name, fmus[name], start_values[name]) for name in names],
            [Connection.parse(text) for text in connections],
        )
        system.port_order()
    except SystemConfigError as error:
        raise ScenarioError(f"{file}: system: {error}") from None
    targets = {c.target for c in system.connections}

    setup = Setup(scenario, system, scenario.settings, {}, [])
    components: dict[Port, list[dist.Component]] = {}
    for spec in scenario.disturbances:
        check(f"{spec.key}.input", spec.port, "input")
        if spec.port in targets:
            raise ScenarioError(f"{file}: {spec.key}.input: {spec.port} is already driven by a connection")
        component = spec.component
        if component is None:  # a sine in units of the plant's gravity torque m_b g l
            plant = setup.parameters("plant")
            try:
                torque = float(plant["m_b"]) * float(plant["g"]) * float(plant["l"])
            except KeyError:
                raise ScenarioError(
                    f"{file}: {spec.key}.gravity_fraction: the plant has no m_b, g and l; give amplitude instead"
                ) from None
            component = dist.Sine(spec.gravity_fraction * torque, **spec.sine)
        components.setdefault(spec.port, []).append(component)
    setup.sources = {str(port): dist.Sum(tuple(parts)) for port, parts in components.items()}

    for spec in scenario.events:
        check(f"{spec.key}.set", spec.port, "changeable")
        if spec.duration is not None and interfaces[spec.port.component].variables[spec.port.variable].causality != (
            "input"
        ):
            raise ScenarioError(f"{file}: {spec.key}.duration: only an input override has a duration")
        setup.events.append(Event(spec.time, spec.port, spec.value))
        if spec.duration is not None:
            setup.events.append(Event(spec.time + spec.duration, spec.port, None))

    recorded = {f"{n}.{o}" for n in names for o in interfaces[n].outputs} | set(setup.sources)
    for expectation in scenario.expectations:
        if expectation.variable is not None and expectation.variable not in recorded:
            raise ScenarioError(
                f"{file}: {expectation.key}.variable: '{expectation.variable}' is not recorded "
                "(outputs of the components and the disturbed inputs are)"
            )
    return setup
