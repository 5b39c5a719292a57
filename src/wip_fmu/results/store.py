"""Results on disk: ``results.csv`` (time and ``component.variable`` columns) and ``summary.json``.

Both files are written to temporary names and moved into place together: the folder is checked
before the run (:func:`check_folder`), and if the second move fails the first is undone, so a
folder holds the earlier pair or the new one, never half of each.
"""

from __future__ import annotations

import csv
import fcntl
import hashlib
import itertools
import json
import os
import platform
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..cosim.result import Result
from ..cosim.row_store import Rows, Table
from ..cosim.values import numeric
from ..distributions import installed_version
from ..errors import InputError
from ..files import file_problem, naming_machine_errors, open_lock, private_folder, read_bounded, signals_deferred
from ..locations import folder_problem
from ..scenario import Scenario, Setup
from .analysis import Verdict
from .marks import Marks, event_mark

RESULTS = "results.csv"
SUMMARY = "summary.json"
LOCK = ".results.lock"


class ResultsError(InputError):
    """A results file that cannot be read: one line naming the file and the reason."""


def scenario_sha256(scenario: Scenario) -> str:
    """What identifies the scenario a result or a checkpoint is of: the sha256 of its file, and of
    the keys the command line set in it (``--set``), when it set any."""
    digest = hashlib.sha256(scenario.path.read_bytes())
    if scenario.overrides:
        digest.update(json.dumps(scenario.overrides, default=str).encode())
    return digest.hexdigest()


def versions() -> dict[str, str]:
    found = {"wip-fmu": __version__, "python": platform.python_version(), "platform": platform.platform()}
    for package in ("fmpy", "pythonfmu", "pythonfmu3", "numpy", "scipy"):
        found[package] = installed_version(package) or "not installed"
    return found


def summary(
    setup: Setup,
    result: Result,
    metrics: dict[str, Any],
    unmeasured: dict[str, str],
    verdicts: list[Verdict],
    wall_time: float,
) -> dict:
    """What ``summary.json`` holds: how the run ended, its numbers (and why one is missing) and
    verdicts, and what produced it."""
    scenario = setup.scenario
    return {
        "status": result.status,
        "complete": result.complete,
        "message": result.message,
        "stop_time": result.stop_time,
        "passed": all(v.passed for v in verdicts),
        "expectations": verdicts,
        "metrics": metrics,
        # why a metric is null for this loop (analysis.unmeasured)
        "unmeasured": unmeasured,
        # the events as the run applied them: time [s], port, value (null: an override released)
        "events": [[e.time, str(e.port), e.value] for e in setup.events],
        # String outputs are not results.csv columns: their value at each recorded point it changed
        "strings": {name: [[t, value] for t, value in changes] for name, changes in result.strings.items()},
        "wall_time": wall_time,
        # what ran the steps (settings.executor says what was asked) and, for the Python one, why
        "executor": {"used": result.executor, "why": result.executor_reason or None},
        # a run paced to the wall clock (--realtime): its points' lateness and slack [s]
        "pacing": result.pacing,
        "scenario": {
            "name": scenario.name,
            "file": scenario.path.resolve(),
            "sha256": scenario_sha256(scenario),
            "set": [f"{key}={value!r}" for key, value in scenario.overrides],
            "description": scenario.description,
            "settings": asdict(setup.settings),
            "document": scenario.document,
        },
        "fmus": {
            c.name: {
                "file": c.fmu.resolve(),
                "model": setup.system.interfaces[c.name].model_name,
                "fmi": f"{setup.system.interfaces[c.name].fmi}.0",
                "guid": result.guids.get(c.name),
                "parameters": setup.parameters(c.name),
            }
            for c in setup.system.components
        },
        "versions": versions(),
    }


#: rows formatted at a time when a table is written (its text never all in memory at once)
CHUNK_ROWS = 20_000
#: how a value is written: 12 significant digits, as numpy.savetxt(fmt="%.12g") would
VALUE_FORMAT = "%.12g"


def write_csv(file, table: Table) -> str:  # noqa: ANN001 - binary file
    """Write ``table`` to ``file`` a chunk of rows at a time; its sha256. Each chunk is formatted
    as one string (numpy.savetxt builds one per row, and a million such strings leave the C
    heap fragmented: the process kept ~180 MB more at the end of a 1000 s run)."""
    digest = hashlib.sha256()

    def put(chunk: bytes) -> None:
        digest.update(chunk)
        file.write(chunk)

    put((",".join(table.columns) + "\n").encode())
    row = ",".join([VALUE_FORMAT] * len(table.columns)) + "\n"
    for chunk in table.chunks(table.columns, CHUNK_ROWS):
        rows = np.column_stack([chunk[name] for name in table.columns])
        put(((row * len(rows)) % tuple(rows.ravel().tolist())).encode())
    return digest.hexdigest()


def check_folder(folder: Path) -> None:
    """Refuse, before anything runs, an output folder where the result pair cannot be written."""
    problem = folder_problem(folder, (RESULTS, SUMMARY, LOCK), "result")
    if problem:
        raise ResultsError(problem)


def holds_complete(folder: Path) -> bool:
    """Whether ``folder`` holds the pair of a run that completed (its summary says so, and the
    table it names is there)."""
    try:
        summary = json.loads((folder / SUMMARY).read_text())
    except (OSError, ValueError):
        return False
    return isinstance(summary, dict) and summary.get("complete") is True and (folder / RESULTS).is_file()


def write(folder: Path, table: Table, summary: dict[str, Any]) -> tuple[Path, Path]:
    """Write ``results.csv`` and ``summary.json`` into ``folder``; the summary records the table's sha256."""
    check_folder(folder)
    folder.mkdir(parents=True, exist_ok=True)
    targets = (folder / RESULTS, folder / SUMMARY)
    with (
        naming_machine_errors(targets[0], "writing the result pair"),
        open_lock(folder / LOCK) as lock,
        private_folder(targets[0]) as private,
    ):
        # two runs into one folder: one pair moves in after the other
        fcntl.flock(lock, fcntl.LOCK_EX)
        _move_in(targets, table, summary, private)
    return targets


def _move_in(targets: tuple[Path, Path], table: Table, summary: dict[str, Any], private: Path) -> None:
    """The pair written in the ``private`` folder and moved onto ``targets``: the table first,
    then the summary; if the summary cannot move, the earlier table is put back."""
    temporary, previous = [private / target.name for target in targets], private / "previous"
    with open(temporary[0], "wb") as file:
        sha256 = write_csv(file, table)
    summary = {**summary, "results": {"file": RESULTS, "rows": table.rows, "sha256": sha256}}
    temporary[1].write_text(json.dumps(summary, indent=2, default=_json_default) + "\n")
    had_table = targets[0].is_file()
    if had_table:
        os.link(targets[0], previous)  # the earlier table, to put back if the summary cannot move
    with signals_deferred():  # a Ctrl-C between the two moves would leave a table its summary does not name
        os.replace(temporary[0], targets[0])
        try:
            os.replace(temporary[1], targets[1])
        except OSError:
            if had_table:
                os.replace(previous, targets[0])
            else:
                targets[0].unlink(missing_ok=True)
            raise


def _json_default(value: Any) -> Any:
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Verdict):
        return asdict(value)
    raise TypeError(f"cannot write {type(value).__name__} to JSON")


def read_table(path: Path) -> Table:
    """A ``results.csv`` as a :class:`~wip_fmu.cosim.row_store.Table`, read a chunk of rows at a
    time (a long run's rows beyond the first ``MEMORY_ROWS`` go to a temporary file)."""
    try:
        with open(path) as file:
            # csv's reader: fmpy quotes every name ("time","plant.theta_b"), we quote none
            header = next(csv.reader([file.readline().strip()]), [])
            if header[:1] != ["time"]:
                raise ResultsError(f"{path}: not a results table: need a 'time' column first and one name per column")
            rows = Rows(len(header))
            while lines := list(itertools.islice(file, CHUNK_ROWS)):
                rows.extend(_parse(lines, len(header), first_line=rows.count + 2, path=path))
    except FileNotFoundError:
        raise ResultsError(f"{path}: no such results file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise ResultsError(f"{path}: not a results table: {error}") from None
    if not rows.count:
        raise ResultsError(f"{path}: not a results table: no rows under the header")
    return Table(header, [rows.array()])


def _parse(lines: list[str], width: int, first_line: int, path: Path) -> np.ndarray:
    """Rows of ``width`` numbers (blank lines skipped); a line that is not gets its number in the error."""
    filled = [line for line in lines if line.strip()]
    if not filled:
        return np.empty((0, width))
    try:
        data = np.loadtxt(filled, delimiter=",", ndmin=2)
        if data.shape == (len(filled), width):
            return data
    except ValueError:
        pass
    for number, line in enumerate(lines, start=first_line):
        if not line.strip():
            continue
        values = line.rstrip("\n").split(",")
        if len(values) != width:
            raise ResultsError(f"{path}: not a results table: line {number}: {len(values)} values for {width} columns")
        for value in values:
            try:
                float(value)
            except ValueError:
                raise ResultsError(f"{path}: not a results table: line {number}: {value!r} is not a number") from None
    raise ResultsError(f"{path}: not a results table: lines {first_line}-{first_line + len(lines) - 1}")


def as_components(table: Table) -> Table:
    """``table`` with its columns named component.variable: one whose names carry no component
    (fmpy's table of the plant alone: time, theta_w, theta_b, ...) is read as the plant's."""
    names = table.columns[1:]
    if any("." in name for name in names) or "theta_b" not in names:
        return table
    return Table([table.columns[0], *(f"plant.{name}" for name in names)], table.blocks)


def read(path: Path) -> dict[str, np.ndarray]:
    """A ``results.csv`` as column name -> values (all in memory)."""
    table = read_table(path)
    return {name: table[name] for name in table}


#: the largest summary.json read [bytes] (the paper's is 12 kB; a run's String changes add to it)
SUMMARY_BYTES = 64 << 20


@dataclass(frozen=True)
class Beside:
    """What the figures and the animation take from the ``summary.json`` beside a results table."""

    name: str | None = None  # the scenario's
    fell: bool = False
    plant: dict[str, Any] | None = None  # the parameters of the body the animation draws
    stop_time: float | None = None  # [s]
    phi: float | None = None  # the controller's boundary layer [rad/s], when it has one
    ground: str | None = None  # the column that says the body is on the ground
    held: tuple[str, ...] = ()  # the components stepped slower than the base step (summary's rates)
    events: tuple[tuple[float, str], ...] = ()  # (time [s], what) of the scenario's [[event]]s

    @property
    def marks(self) -> Marks:
        """What the run's figures marked: its boundary layer, its events, its fall."""
        return Marks(self.phi, self.events, self.stop_time if self.fell else None, self.held)


def summary_beside(results_csv: Path) -> Beside:
    """The facts of the ``summary.json`` beside ``results_csv``: none when there is no summary (a
    table alone is drawn as it is); a summary that is not what ``wip-fmu run`` writes (not JSON, a
    list, a scenario that is a string, ...) is a ResultsError naming the file and the key."""
    path = results_csv.parent / SUMMARY
    if file_problem(path) == "not found":
        return Beside()
    try:
        data = read_bounded(path, SUMMARY_BYTES)
        document = json.loads(data) if len(data) <= SUMMARY_BYTES else None
    except (OSError, ValueError) as error:
        reason = error.strerror if isinstance(error, OSError) and error.strerror else error
        raise ResultsError(f"{path}: not a summary written by `wip-fmu run`: {reason}") from None

    def table(value: Any, key: str) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise ResultsError(
                f"{path}: {key}: a table in a summary written by `wip-fmu run`, got {type(value).__name__}"
            )
        return value

    def entry(parent: dict[str, Any], key: str, name: str) -> dict[str, Any]:
        value = parent.get(key)
        return {} if value is None else table(value, name)

    top = table(document, "(the file)")
    scenario, metrics = entry(top, "scenario", "scenario"), entry(top, "metrics", "metrics")
    drawn, rates = entry(top, "drawn", "drawn"), entry(top, "rates", "rates")
    step = entry(scenario, "settings", "scenario.settings").get("step")
    slower = (lambda rate: numeric(rate) and rate > step * (1 + 1e-9)) if numeric(step) else (lambda _rate: False)
    held = tuple(sorted(name for name, rate in rates.items() if slower(rate)))
    body, phi, ground = drawn.get("body"), drawn.get("boundary_layer"), drawn.get("ground_contact")
    for key, name in (("body", body), ("ground_contact", ground)):
        if name is not None and not isinstance(name, str):
            raise ResultsError(f"{path}: drawn.{key}: a name in a summary written by `wip-fmu run`, got {name!r}")
    fmus = entry(top, "fmus", "fmus")
    plant = entry(fmus, body, f"fmus.{body}").get("parameters") if body is not None else None
    name = scenario.get("name")
    stop = top.get("stop_time")
    applied = top.get("events")
    events = [
        event_mark(float(e[0]), e[1], e[2])
        for e in (applied if isinstance(applied, list) else [])
        if isinstance(e, list) and len(e) == 3 and numeric(e[0]) and isinstance(e[1], str)
    ]
    return Beside(
        name=name if isinstance(name, str) else None,
        fell=metrics.get("fell") is True,
        plant=table(plant, f"fmus.{body}.parameters") if plant is not None else None,
        stop_time=float(stop) if numeric(stop) else None,
        phi=float(phi) if numeric(phi) else None,
        ground=ground,
        held=held,
        events=tuple(sorted(events)),
    )
