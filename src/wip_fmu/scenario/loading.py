"""Loading: a scenario file checked alone (keys, types, ranges, the CSV tables) into a :class:`Scenario`."""

from __future__ import annotations

import copy
import csv
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

from ..cosim.settings import ALGORITHM_NAMES, Settings
from ..cosim.system import Connection, Port, SystemConfigError
from ..files import file_problem, read_bounded
from ..model import disturbances as dist
from ..suggest import did_you_mean
from ..systems import TEMPLATES, Template, owner_of
from .reader import MISSING, Files, ScenarioError, TomlTable, is_number, read_toml, show
from .specs import (
    SECTIONS,
    DisturbanceSpec,
    EventSpec,
    Expectation,
    Scenario,
    StartValue,
    TimingSpec,
)


def load(path: str | Path) -> Scenario:
    """Read and check a scenario file (without the FMUs: see :func:`bind`)."""
    return from_document(read_toml(Path(path)), Path(path))


def from_document(document: dict[str, Any], path: Path, located: dict[Path, Path] | None = None) -> Scenario:
    """Check a scenario given as the TOML document of ``path`` (relative files are found from
    there; ``located`` maps such a file to where its content is on this machine, for a worker that
    was given it)."""
    document = copy.deepcopy(document)
    top = TomlTable(path, document, "", Files(located))
    description = top.string("description", "")
    settings = _settings(top.table("simulation"))
    timing = _timing(top.table("timing"))

    system = top.table("system")
    template = TEMPLATES[system.string("controller", "tsmc", tuple(TEMPLATES))]
    fmus = {name: _fmu_path(system, "fmus", name, value) for name, value in system.table("fmus").rest().items()}
    added = tuple(name for name in fmus if name not in template.fmus)
    for name in added:
        if name in (*SECTIONS, *template.tables) or not name.isidentifier():
            raise system.error(f"fmus.{name}", "a component name must be an identifier and not a section name")
    fmi = _fmi_version(system)
    settings = _rates(system.table("rates"), settings, [*template.fmus, *added])
    connect = system.strings("connect")
    disconnect = system.strings("disconnect")
    for key, texts in (("connect", connect), ("disconnect", disconnect)):
        for text in texts:
            try:
                Connection.parse(text)
            except SystemConfigError as error:
                raise system.error(key, str(error)) from None
    system.done()

    start_values = _key_tables(top, template)
    design = _design(top, template)
    disturbances = tuple(_disturbance(t, template) for t in top.tables("disturbance"))
    events = tuple(_event(t, settings) for t in top.tables("event"))
    expectations = tuple(_expectation(t) for t in top.tables("expect"))
    components = set(template.fmus) | set(added)
    for name in list(top.data):
        if name not in components:
            continue
        section = top.table(name)
        for variable in list(section.data):
            start_values.append(StartValue(name, variable, section.value(variable), section.key(variable)))
    for name in top.data:
        known = [*SECTIONS, *template.tables, *sorted(components)]
        raise ScenarioError(f"{path}: {name}: unknown key{did_you_mean(name, known)} (expected: {', '.join(known)})")
    return Scenario(
        path=path,
        description=description,
        settings=settings,
        fmus=fmus,
        added=added,
        connect=connect,
        disconnect=disconnect,
        start_values=tuple(start_values),
        disturbances=disturbances,
        events=events,
        expectations=expectations,
        document=document,
        template=template.name,
        design=design,
        files=tuple(dict.fromkeys(top.files.named)),
        fmi=fmi,
        timing=timing,
    )


def _fmi_version(table: TomlTable) -> int:
    from .. import FMI_VERSIONS as VERSIONS

    version = table.raw("fmi", 2)
    if isinstance(version, bool) or not isinstance(version, int) or version not in VERSIONS:
        raise table.error(
            "fmi", f"must be the FMI version of the built FMUs, {' or '.join(map(str, VERSIONS))}, got {show(version)}"
        )
    return version


def _design(top: TomlTable, template: Template) -> Any:
    """The template's design table as its reader checks it (None without one); a table of another
    template's is refused, naming that template."""
    for name in list(top.data):
        other = owner_of(name)
        if other is not None and other is not template:
            mine = f'a table of [system] controller = "{other.name}", not of "{template.name}"'
            raise top.table(name).error(None, mine)
    if template.design is None:
        return None
    table = top.table(template.design.table)
    return template.design.read(table) if table.data else None


def _key_tables(top: TomlTable, template: Template) -> list[StartValue]:
    """The start values of the template's key tables ([initial], [nominal], ...); the FMUs judge
    each value at binding, the table's own check (if any) here."""
    start_values: list[StartValue] = []
    for spec in template.key_tables:
        table = top.table(spec.name)
        for key, parameter in spec.parameters.items():
            value = table.number(key, None)
            if value is None:
                continue
            reason = spec.check(key, value)
            if reason is not None:
                raise table.error(key, reason)
            start_values += [StartValue(c, parameter, value, table.key(key)) for c in spec.components]
        table.done()
    return start_values


def _timing(table: TomlTable) -> TimingSpec:
    """[timing]: ``delay`` [s] >= 0; ``jitter`` [s] >= 0 (at most the step: checked at binding, when
    the run's step is known), with ``seed`` (an integer >= 0) when > 0; ``[timing.quantization]``
    port -> resolution > 0."""
    delay = table.number("delay", 0.0, minimum=0.0)
    jitter = table.number("jitter", 0.0, minimum=0.0)
    seed = table.integer("seed", None if jitter > 0.0 else 0, minimum=0)
    if seed is None:
        raise table.error("seed", "required with a jitter (the offsets are drawn from it)")
    levels = table.table("quantization")
    quantization = []
    for port in list(levels.data):  # "component.variable" = resolution
        quantization.append((port, levels.number(port, minimum=0.0, above=True), levels.key(port)))
    levels.done()
    table.done()
    return TimingSpec(delay, tuple(quantization), jitter, seed)


def _rates(table: TomlTable, settings: Settings, components: list[str]) -> Settings:
    """``settings`` with ``[system.rates]``: a component's communication step [s], a whole multiple of
    the base step (``[simulation] step``); a component it does not name steps at the base step."""
    rates = []
    for name in list(table.data):
        if name not in components:
            raise table.error(
                name, f"no component '{name}'{did_you_mean(name, components)} (the system has {', '.join(components)})"
            )
        rates.append((name, table.number(name, minimum=0.0, above=True)))
    table.done()
    settings = replace(settings, rates=tuple(rates))
    problem = settings.problem()
    if problem is not None:
        raise table.error(problem[0].removeprefix("rates."), problem[1])
    return settings


def _settings(table: TomlTable) -> Settings:
    defaults = Settings()
    start = table.number("start", defaults.start)
    stop = table.number("stop", defaults.stop)
    step = table.number("step", defaults.step)
    interval = table.number("output_interval", None)
    algorithm = table.string("algorithm", defaults.algorithm, ALGORITHM_NAMES)
    table.done()
    settings = Settings(start, stop, step, interval, algorithm)
    problem = settings.problem()
    if problem is not None:
        raise table.error(*problem)
    return settings


def _fmu_path(table: TomlTable, key: str, name: str, value: Any) -> Path:
    if not isinstance(value, str):
        raise table.error(f"{key}.{name}", f"must be the path of an FMU, got {show(value)}")
    path, here = table.find(value)
    problem = file_problem(here)
    if problem is not None:
        raise table.error(f"{key}.{name}", f"FMU file {path}: {problem}")
    return here


def _port(table: TomlTable, name: str, default: Any = MISSING) -> Port:
    text = table.string(name, default)
    try:
        return Port.parse(text)
    except SystemConfigError as error:
        raise table.error(name, str(error)) from None


def _disturbance(table: TomlTable, template: Template) -> DisturbanceSpec:
    kinds = ("sine", "step", "pulse", "ramp", "chirp", "noise", "table")
    kind = table.string("kind", choices=kinds)
    port = _port(table, "input", template.disturbed or MISSING)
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
            table.integer("lines", 64, minimum=1, maximum=MAX_NOISE_LINES),
        )
    else:
        component = _csv_table(table, table.string("file"), table.string("column", None))
    table.done()
    return DisturbanceSpec(port, component, table.where)


#: the most sine lines of a band-limited noise (its cost per evaluation grows with them)
MAX_NOISE_LINES = 4096
#: the largest CSV table read
MAX_TABLE_BYTES = 64 << 20


def _csv_table(table: TomlTable, name: str, column: str | None) -> dist.Table:
    """A table disturbance from a CSV file: a header row, time [s] in the first column."""
    path, here = table.find(name)
    where = f"{table.file}: {table.key('file')}"
    try:
        data = read_bounded(here, MAX_TABLE_BYTES)
        if len(data) > MAX_TABLE_BYTES:
            raise ScenarioError(f"{where}: {path} is larger than {MAX_TABLE_BYTES >> 20} MiB")
        rows = list(csv.reader(data.decode("utf-8").splitlines()))
    except FileNotFoundError:
        raise ScenarioError(f"{where}: CSV file {path} not found") from None
    except OSError as error:
        raise ScenarioError(f"{where}: cannot read {path}: {error.strerror or error}") from None
    except (UnicodeDecodeError, csv.Error) as error:
        raise ScenarioError(f"{where}: cannot read {path}: {error}") from None
    if len(rows) < 2:
        raise ScenarioError(f"{where}: {path} needs a header row and at least one data row")
    header = [h.strip() for h in rows[0]]
    if header and is_number(header[0]):
        raise ScenarioError(f"{where}: {path}: the first row must be a header (column names), got {rows[0]}")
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
    value = table.value("value")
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
