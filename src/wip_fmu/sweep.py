"""Sweeps: many runs of one base scenario with some of its values changed, in parallel.

A sweep file (TOML, keys in ``sweeps/README.md``) names a base scenario and the values to vary,
by their scenario keys (``plant.m_b``, ``initial.theta_b``, ``simulation.step``,
``disturbance[1].gravity_fraction``, ...): a grid (every combination) or a Monte Carlo sample
(seeded). Each run is a row of ``runs.csv``: its values, its status and its metrics, written as
it finishes, so that a stopped sweep resumes where it was. Runs go to local worker processes or to
a Dask cluster through the same ``submit`` path.
"""

from __future__ import annotations

import contextlib
import copy
import csv
import fcntl
import hashlib
import itertools
import json
import math
import os
import queue
import re
import signal
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Future
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from .analysis import METRICS, SWEEP_METRICS
from .cosim.settings import Settings
from .cosim.values import numeric
from .errors import InputError
from .locations import folder_problem
from .parcel import Parcel, pack, unpack
from .scenario import ScenarioError, TomlTable, from_document, read_toml

RUNS = "runs.csv"
LOCK = ".lock"
DEFINITION = "sweep.json"
#: the status of a run whose worker was lost (it died each time the run was tried)
LOST = "lost"
#: the status of a run that took longer than the sweep's --timeout
TIMEOUT = "timeout"
_KEY = re.compile(r"^[A-Za-z_]\w*(\[\d+\])?(\.[A-Za-z_]\w*(\[\d+\])?)*$")


#: the most runs a sweep may have (grid points or Monte Carlo samples)
MAX_RUNS = 10**6
#: the most runs started and not finished: enough for a thousand workers, few scenarios in memory
IN_FLIGHT = 1024


class SweepError(InputError):
    """A sweep that cannot run as written: one line naming the file, the key and the reason."""


@dataclass(frozen=True)
class Parameter:
    """One swept scenario key, with its grid values or its Monte Carlo distribution."""

    key: str
    values: tuple[float | str | bool, ...] = ()
    uniform: tuple[float, float] | None = None
    normal: tuple[float, float] | None = None
    log: bool = False  # a uniform distribution of the logarithm


@dataclass(frozen=True)
class Sweep:
    path: Path
    description: str
    scenario: Path
    document: dict[str, Any]  # the base scenario's TOML
    mode: str  # "grid" or "monte-carlo"
    parameters: tuple[Parameter, ...]
    samples: int
    seed: int
    reference: bool  # compute each run's difference from the monolithic reference
    fmus: str | None
    fmi: int = 2  # the FMI version of the built FMUs the runs are on (the base scenario's [system] fmi)

    @property
    def digest(self) -> str:
        """What identifies the sweep's runs: the base scenario and the sweep definition."""
        text = json.dumps(
            [self.document, self.mode, [p.__dict__ for p in self.parameters], self.samples, self.seed, self.reference],
            sort_keys=True,
            default=str,
        )
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def runs(self) -> list[dict[str, float | str]]:
        """Every run's values, in order: the grid's combinations or the seeded sample."""
        if self.mode == "grid":
            keys = [p.key for p in self.parameters]
            return [dict(zip(keys, combo)) for combo in itertools.product(*(p.values for p in self.parameters))]
        rng = np.random.default_rng(self.seed)
        draws = {}
        for p in self.parameters:
            if p.normal is not None:
                draws[p.key] = rng.normal(p.normal[0], p.normal[1], self.samples)
            elif p.log:
                draws[p.key] = np.exp(rng.uniform(math.log(p.uniform[0]), math.log(p.uniform[1]), self.samples))
            else:
                draws[p.key] = rng.uniform(p.uniform[0], p.uniform[1], self.samples)
        return [{key: float(values[i]) for key, values in draws.items()} for i in range(self.samples)]


def load(path: str | Path) -> Sweep:
    """Read and check a sweep file and its base scenario (every run's scenario is checked as it is made)."""
    path = Path(path)
    top = TomlTable(path, read_toml(path, "sweep"), "")
    description = top.string("description", "")
    scenario = (path.parent / top.string("scenario")).resolve()
    mode = top.string("mode", "grid", ("grid", "monte-carlo"))
    samples = top.integer("samples", 0, minimum=0, maximum=MAX_RUNS)
    seed = top.integer("seed", 0, minimum=0)
    reference = top.boolean("reference", False)
    fmus = top.string("fmus", None)
    parameters = tuple(_parameter(t, mode) for t in top.tables("parameter"))
    top.done()
    if not parameters:
        raise SweepError(f"{path}: parameter: give at least one [[parameter]]")
    keys = [p.key for p in parameters]
    for n, key in enumerate(keys, start=1):
        if key in keys[: n - 1]:
            raise SweepError(f"{path}: parameter[{n}].key: {key} is already swept by parameter[{keys.index(key) + 1}]")
    if mode == "grid" and math.prod(len(p.values) for p in parameters) > MAX_RUNS:
        count = math.prod(len(p.values) for p in parameters)
        raise SweepError(f"{path}: parameter: the grid has {count:.3g} runs; the limit is {MAX_RUNS:.0e}")
    if mode == "monte-carlo" and samples < 1:
        raise SweepError(f"{path}: samples: a Monte Carlo sweep needs samples >= 1")
    try:
        base = read_toml(scenario)
    except ScenarioError as error:
        raise SweepError(f"{path}: scenario: {error}") from None
    sweep = Sweep(
        path,
        description,
        scenario,
        base,
        mode,
        parameters,
        samples,
        seed,
        reference,
        None if fmus is None else str((path.parent / fmus).resolve()),
    )
    first = sweep.runs()[0]
    try:
        made = from_document(with_values(base, first, path), scenario)
    except (ScenarioError, SweepError) as error:
        raise SweepError(f"{path}: the first run does not make a valid scenario: {error}") from None
    return replace(sweep, fmi=made.fmi)


def _parameter(table: TomlTable, mode: str) -> Parameter:
    key = table.string("key")
    if not _KEY.match(key):
        raise table.error("key", f"'{key}' is not a scenario key (write table.key or list[n].key)")
    if mode == "grid":
        if table.has("values") == table.has("start"):
            raise table.error(None, "give values = [...] or start, stop and count")
        if table.has("values"):
            raw = table.raw("values", None)
            numbers = isinstance(raw, list) and all(map(numeric, raw))
            words = isinstance(raw, list) and all(isinstance(v, str) for v in raw)
            flags = isinstance(raw, list) and all(isinstance(v, bool) for v in raw)  # a Boolean parameter
            if not raw or not (numbers or words or flags):
                raise table.error(
                    "values",
                    "must be a non-empty list of numbers, of strings (system.controller, a String or an "
                    "Enumeration by name) or of true/false",
                )
            values = tuple(float(v) for v in raw) if numbers else tuple(raw)
            if numbers and not all(map(math.isfinite, values)):
                raise table.error("values", f"must be finite numbers, got {list(raw)}")
        else:
            start, stop = table.number("start"), table.number("stop")
            count = table.integer("count", minimum=2, maximum=MAX_RUNS)
            log = table.boolean("log", False)
            if log and (start <= 0 or stop <= 0):
                raise table.error("log", "a logarithmic range needs start and stop > 0")
            values = tuple(np.geomspace(start, stop, count) if log else np.linspace(start, stop, count))
        table.done()
        return Parameter(key, values=values)
    if table.has("uniform") == table.has("normal"):
        raise table.error(None, "give uniform = [low, high] or normal = [mean, std]")
    kind = "uniform" if table.has("uniform") else "normal"
    pair = table.raw(kind, None)
    numbers = isinstance(pair, list) and all(map(numeric, pair))
    if not (numbers and len(pair) == 2 and all(math.isfinite(v) for v in pair)):
        raise table.error(kind, f"must be two finite numbers, got {pair!r}")
    log = table.boolean("log", False)
    table.done()
    low, high = float(pair[0]), float(pair[1])
    if kind == "uniform" and not low < high:
        raise table.error(kind, f"needs low < high, got {low:g}, {high:g}")
    if not math.isfinite(high - low):
        raise table.error(kind, f"spans more than a float holds: {low:g}, {high:g}")
    if kind == "normal" and high <= 0:
        raise table.error(kind, f"needs std > 0, got {high:g}")
    if log and (kind != "uniform" or low <= 0):
        raise table.error("log", "a logarithmic distribution needs uniform bounds > 0")
    return Parameter(key, **{kind: (low, high)}, log=log)


def with_values(document: dict[str, Any], values: dict[str, float | str], where: Path) -> dict[str, Any]:
    """A copy of the scenario ``document`` with each key of ``values`` set (tables made as needed),
    without its expectations: a sweep compares runs by their metrics."""
    document = copy.deepcopy(document)
    document.pop("expect", None)
    for key, value in values.items():
        node: Any = document
        parts = key.split(".")
        for i, part in enumerate(parts):
            name, _, index = part.partition("[")
            last = i == len(parts) - 1
            if index:
                items = node.get(name)
                n = int(index[:-1])
                if not isinstance(items, list) or not 1 <= n <= len(items):
                    raise SweepError(f"{where}: parameter {key}: the scenario has no {name}[{n}]")
                if last:
                    raise SweepError(f"{where}: parameter {key}: a value must name a key inside {name}[{n}]")
                node = items[n - 1]
            elif last:
                node[name] = value
            else:
                node = node.setdefault(name, {})
                if not isinstance(node, dict):
                    raise SweepError(f"{where}: parameter {key}: {name} is not a table")
    simulation = document.get("simulation", {})
    step, interval = values.get("simulation.step"), simulation.get("output_interval")
    numbers = numeric(step) and numeric(interval)
    # a swept step takes the rule of `wip-fmu run --step` (Settings.with_step) for the output interval
    if numbers and Settings(step=step, output_interval=interval).with_step(step).output_interval is None:
        del simulation["output_interval"]
    return document


def run_one(
    document: dict[str, Any], scenario_path: str, fmu_dir: str, reference: bool, parcel: Parcel | None = None
) -> dict[str, Any]:
    """One run in a worker: the scenario, the master, the metrics. Never raises for a run that fails:
    the row says what happened. With a ``parcel``, every file comes from it, none from the client's
    paths (the worker may not see them)."""
    from . import analysis
    from .cosim.master import simulate
    from .cosim.recording import give_back_large_buffers
    from .scenario import bind

    give_back_large_buffers()  # in a worker process of its own: a long run's memory stays bounded
    started = time.perf_counter()
    try:
        located = None
        if parcel is not None:
            fmu_dir, located = unpack(parcel)
        setup = bind(from_document(document, Path(scenario_path), located), Path(fmu_dir))
        result = simulate(setup.system, setup.settings, setup.sources, setup.events)
    except Exception as error:  # noqa: BLE001 - a row, not a crashed sweep
        return {
            "status": "invalid",
            "message": str(error).replace("\n", " "),
            "wall_time": time.perf_counter() - started,
        }
    wall = time.perf_counter() - started
    truth = analysis.truth_columns(result, setup)
    row: dict[str, Any] = {"status": result.status, "message": result.message, "wall_time": wall}
    row.update(analysis.metrics(result, setup, truth))
    if reference and result.complete:
        row["reference_error"] = analysis.reference_error(result, setup)
    return row


def _outcome(future: Future) -> dict[str, Any]:
    """A finished run's row values; a run whose worker was lost (it died each time it was tried)
    is a row too, with status ``lost``: the other runs go on."""
    try:
        return future.result()
    except TimeoutError as error:  # the pool stopped the run's process (sweep --timeout)
        return {"status": TIMEOUT, "message": f"the run took longer than its timeout ({error or 'stopped'})"}
    except Exception as error:  # noqa: BLE001 - run_one never raises: this is the worker's end
        reason = str(error).replace("\n", " ") or "no message"
        code = getattr(error, "exitcode", None)  # a local worker process's (pebble.ProcessExpired)
        if isinstance(code, int):
            reason += f", killed by signal {-code} ({signal.strsignal(-code)})" if code < 0 else f", exit code {code}"
        return {"status": LOST, "message": f"the run's worker was lost ({type(error).__name__}: {reason})"}


def _steps(document: dict[str, Any], values: dict[str, float | str]) -> float:
    """About how many steps a run takes: its (stop - start) / step, from the swept values or the
    base scenario (1 where one of them is not a number: the scenario check will say)."""
    simulation = document.get("simulation", {})
    span = [values.get(f"simulation.{key}", simulation.get(key)) for key in ("start", "stop", "step")]
    start, stop, step = (v if numeric(v) else None for v in span)
    start = 0.0 if start is None else start
    if stop is None or step is None or not step > 0:
        return 1.0
    return max((stop - start) / step, 1.0)


def _completed(todo: list[int], start: Callable[[int], Future]) -> Iterator[tuple[int, dict[str, Any]]]:
    """(run, row values) of each of ``todo`` as it finishes, started by ``start(run)``, with at most
    IN_FLIGHT started and unfinished: a sweep of a million runs holds a thousand scenarios, not all."""
    finished: queue.SimpleQueue = queue.SimpleQueue()  # filled by the futures' callbacks, in their threads
    waiting = iter(todo)

    def launch(count: int) -> int:
        started = 0
        for i in itertools.islice(waiting, count):
            start(i).add_done_callback(lambda future, i=i: finished.put((i, future)))
            started += 1
        return started

    running = launch(IN_FLIGHT)
    while running:
        i, future = finished.get()
        yield i, _outcome(future)
        running += launch(1) - 1


def _drop_torn_row(path: Path) -> None:
    """Cut a last row that a kill left without its line end: that run is run again."""
    try:
        with open(path, "rb+") as file:
            data = file.read()
            if data and not data.endswith(b"\n"):
                file.truncate(data.rfind(b"\n") + 1)
    except FileNotFoundError:
        pass


def _drop_lost_rows(path: Path) -> None:
    """Remove the rows of runs whose worker was lost: a rerun runs them again (the file is
    replaced whole, so that a kill leaves the old one or the new one)."""
    try:
        with open(path, newline="") as file:
            reader = csv.DictReader(file)
            rows = list(reader)
    except FileNotFoundError:
        return
    kept = [row for row in rows if row.get("status") != LOST]
    if len(kept) < len(rows):
        temporary = path.with_name(f".{RUNS}.{os.getpid()}.tmp")
        with open(temporary, "w", newline="") as file:
            writer = csv.DictWriter(file, fieldnames=reader.fieldnames)
            writer.writeheader()
            writer.writerows(kept)
        os.replace(temporary, path)


def read_rows(folder: Path) -> list[dict[str, str]]:
    try:
        with open(folder / RUNS, newline="") as file:
            return list(csv.DictReader(file))
    except FileNotFoundError:
        return []


def execute(
    sweep: Sweep,
    folder: Path,
    fmu_dir: Path,
    submit: Callable[..., Future],
    progress: Callable[[int, int], None] | None = None,
    share: Callable[[Parcel], Any] | None = None,
) -> Path:
    """Run every run of ``sweep`` not yet in ``folder/runs.csv``, appending rows as runs finish.

    The first run is bound to the FMUs first, so that a key the FMUs do not have is one error
    before anything runs, not a sweep of invalid rows. With ``share`` (workers that may not see
    this machine's files), the runs carry a :class:`~wip_fmu.parcel.Parcel` of every file they
    read, shared once."""
    runs = sweep.runs()
    try:
        fmus, files = _files_read(sweep, runs if share else runs[:1], fmu_dir)
    except ScenarioError as error:
        raise SweepError(f"{sweep.path}: the first run does not make a valid scenario: {error}") from None
    check_folder(folder)
    folder.mkdir(parents=True, exist_ok=True)
    shared = None if share is None else share(pack(fmu_dir, fmus, files))
    with _exclusive(folder):
        return _execute(sweep, runs, folder, fmu_dir, submit, progress, shared)


def _files_read(sweep: Sweep, runs: list[dict[str, float | str]], fmu_dir: Path) -> tuple[list[Path], list[Path]]:
    """(the FMUs, the other files) the runs read: those of the first run and of one run per other
    choice of the swept strings (a number never names a file); binding the first run raises its
    ScenarioError, another run that does not bind is left to its own row."""
    from .scenario import bind

    choices: dict[tuple, dict[str, float | str]] = {}
    for values in runs:
        choices.setdefault(tuple((k, v) for k, v in values.items() if isinstance(v, str)), values)
    fmus: set[Path] = set()
    files: set[Path] = set()
    for n, values in enumerate([runs[0], *choices.values()]):
        try:
            setup = bind(from_document(with_values(sweep.document, values, sweep.path), sweep.scenario), fmu_dir)
        except ScenarioError:
            if n == 0:
                raise
            continue
        fmus |= {component.fmu for component in setup.system.components}
        files |= set(setup.scenario.files)
    return sorted(fmus), sorted(files)


def check_folder(folder: Path) -> None:
    """Refuse, before anything runs, a sweep folder under a file or with a folder where its files go."""
    problem = folder_problem(folder, (DEFINITION, RUNS, LOCK), "sweep")
    if problem:
        raise SweepError(problem)


@contextlib.contextmanager
def _exclusive(folder: Path) -> Iterator[None]:
    """Hold the folder's lock for the sweep: a second sweep into it is refused while this one runs
    (the lock goes with the process, however it ends)."""
    with open(folder / LOCK, "a+") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock.seek(0)
            holder = lock.read().strip() or "another process"
            raise SweepError(
                f"{folder}: a sweep is running into this folder ({holder}); wait or use another folder"
            ) from None
        lock.seek(0)
        lock.truncate()
        lock.write(f"pid {os.getpid()}\n")
        lock.flush()
        yield


def _execute(sweep, runs, folder, fmu_dir, submit, progress, shared) -> Path:  # noqa: ANN001
    definition = folder / DEFINITION
    record = {"digest": sweep.digest, "sweep": str(sweep.path), "scenario": str(sweep.scenario), "mode": sweep.mode}
    if definition.exists():
        try:
            previous = json.loads(definition.read_text()).get("digest")
        except (ValueError, AttributeError):
            previous = None  # an empty or torn record (a kill while it was written): not this sweep's
        if previous is None:
            raise SweepError(f"{definition}: not a sweep record; remove it or use another folder")
        if previous != sweep.digest:
            raise SweepError(f"{folder}: holds the runs of another sweep (digest {previous}); use another folder")
    else:
        temporary = definition.with_name(f".{DEFINITION}.{os.getpid()}.tmp")
        temporary.write_text(json.dumps(record, indent=1) + "\n")
        os.replace(temporary, definition)
    _drop_torn_row(folder / RUNS)
    _drop_lost_rows(folder / RUNS)
    keys = [p.key for p in sweep.parameters]
    columns = ["run", *keys, "status", *METRICS, *SWEEP_METRICS, "message"]
    done = {int(row["run"]) for row in read_rows(folder) if row.get("run", "").isdigit()}
    # the longest runs first, so that the sweep does not end waiting for one that started last
    todo = sorted((i for i in range(len(runs)) if i not in done), key=lambda i: -_steps(sweep.document, runs[i]))
    # a sweep killed before its header was written leaves an empty file: it gets the header too
    new_file = not (folder / RUNS).exists() or (folder / RUNS).stat().st_size == 0

    def arguments(i: int) -> tuple:
        document = with_values(sweep.document, runs[i], sweep.path)
        return (document, str(sweep.scenario), str(fmu_dir), sweep.reference, *([shared] if shared is not None else []))

    with open(folder / RUNS, "a", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=columns)  # a value without a column is an error
        if new_file:
            writer.writeheader()
        finished = len(done)
        if progress:
            progress(finished, len(runs))
        for i, outcome in _completed(todo, lambda i: submit(run_one, *arguments(i))):
            row = {"run": i, **runs[i], **outcome}
            writer.writerow({k: ("" if v is None else v) for k, v in row.items()})
            file.flush()
            finished += 1
            if progress:
                progress(finished, len(runs))
    return folder / RUNS
