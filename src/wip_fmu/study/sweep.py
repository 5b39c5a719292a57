"""Sweeps run: many runs of one base scenario with some of its values changed, in parallel.

Each run of a sweep (:mod:`.sweep_file`) is a row of ``runs.csv``: its values, its status and its
metrics, written as it finishes, so that a stopped sweep resumes where it was. Runs go to local
worker processes or to a Dask cluster through the same ``submit`` path.
"""

from __future__ import annotations

import contextlib
import csv
import fcntl
import functools
import itertools
import json
import os
import queue
import signal
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Future
from contextlib import AbstractContextManager
from pathlib import Path
from typing import Any

from ..cosim.values import numeric
from ..errors import MachineError
from ..files import open_appending, open_lock, writing
from ..locations import folder_problem
from ..results.analysis import METRICS, SWEEP_METRICS
from ..scenario import ScenarioError, from_document
from .parcel import Parcel, pack, unpack
from .sweep_file import Sweep, SweepError, with_values
from .workers import WorkersLostError

RUNS = "runs.csv"

LOCK = ".lock"

DEFINITION = "sweep.json"

#: the status of a run whose worker was lost (it died each time the run was tried)
LOST = "lost"
#: a run that the machine's memory could not hold (a MemoryError in its worker, or a worker that
#: died loading a library for want of address space): never a row, it stops the sweep (exit 74)
OUT_OF_MEMORY = "out of memory"
#: what a worker's end says when it could not map a library (the address-space limit reached)
_NO_MEMORY_TO_LOAD = ("failed to map segment", "Cannot allocate memory", "Memory allocation still failed")
#: the sweep stops when its first runs' workers all die (every run would be lost): this many
FIRST_LOST = 3

#: the status of a run that took longer than the sweep's --timeout
TIMEOUT = "timeout"

#: the most runs started and not finished: enough for a thousand workers, few scenarios in memory
IN_FLIGHT = 1024


def execute_run(setup: Any, **options: Any) -> Any:
    """:func:`wip_fmu.runs.execute`, imported in the worker when it first runs one."""
    from ..runs import execute

    return execute(setup, **options)


def run_one(
    document: dict[str, Any],
    scenario_path: str,
    fmu_dir: str,
    reference: bool,
    parcel: Parcel | None = None,
    branch: tuple[str, str] | None = None,
) -> dict[str, Any]:
    """One run in a worker: the scenario, the master, the metrics. Never raises for a run that fails:
    the row says what happened. With a ``parcel``, every file comes from it, none from the client's
    paths (the worker may not see them). ``branch``: (the common start's checkpoint file, the base
    scenario's document as JSON): the run goes on from there (:mod:`.branching`)."""
    from ..cosim.heap import give_back_large_buffers
    from ..results import analysis
    from ..scenario import bind

    give_back_large_buffers()  # in a worker process of its own: a long run's memory stays bounded
    started = time.perf_counter()
    try:
        located, fmus = None, Path(fmu_dir)
        if parcel is not None:
            fmus, located = unpack(parcel)
        with bind(from_document(document, Path(scenario_path), located), fmus, keep=True) as setup:
            resume = None
            if branch is not None:
                from .branching import resumed

                file = Path(branch[0])
                resume = resumed(setup, branch[1], (located or {}).get(file, file), fmus)
            bound = time.perf_counter()
            run = execute_run(setup, resume=resume)
    except MemoryError as error:  # the machine's limit, not the run's: the sweep stops (Sweep.execute)
        return {"status": OUT_OF_MEMORY, "message": f"MemoryError: {error}".rstrip(": ")}
    except Exception as error:  # noqa: BLE001 - a row, not a crashed sweep
        return {
            "status": "invalid",
            "message": str(error).replace("\n", " "),
            "wall_time": time.perf_counter() - started,
        }
    result = run.result
    wall = bound - started + run.wall_time  # binding and the run, not the metrics
    row: dict[str, Any] = {"status": result.status, "message": result.message, "wall_time": wall}
    row.update(run.metrics)
    if reference and result.complete:
        row["reference_error"] = analysis.reference_error(result, setup)
    return row


#: why a run's error is the end of every worker, or None (``Workers.gone``)
Gone = Callable[[BaseException], str | None]


def _outcome(future: Future, gone: Gone | None = None, rows: Path | None = None) -> dict[str, Any]:
    """A finished run's row values; a run whose worker was lost (it died each time it was tried)
    is a row too, with status ``lost``: the other runs go on. An error that ``gone`` says is the
    end of every worker (a Dask scheduler that died) ends the sweep instead: WorkersLostError."""
    try:
        return future.result()
    except TimeoutError as error:  # the pool stopped the run's process (sweep --timeout)
        return {"status": TIMEOUT, "message": f"the run took longer than its timeout ({error or 'stopped'})"}
    except Exception as error:  # noqa: BLE001 - run_one never raises: this is the worker's end
        lost = gone(error) if gone is not None else None
        if lost is not None:
            raise WorkersLostError(f"{lost}: the rows done are kept in {rows}; run the sweep again to go on") from None
        reason = str(error).replace("\n", " ") or "no message"
        if isinstance(error, MemoryError) or any(words in reason for words in _NO_MEMORY_TO_LOAD):
            return {"status": OUT_OF_MEMORY, "message": f"{type(error).__name__}: {reason}"}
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


def _put(finished: queue.SimpleQueue, i: int, future: Future) -> None:
    """A finished run's future, queued with its index (a done callback, from any thread)."""
    finished.put((i, future))


def _completed(
    todo: list[int], start: Callable[[int], Future], gone: Gone | None, rows: Path
) -> Iterator[tuple[int, dict[str, Any]]]:
    """(run, row values) of each of ``todo`` as it finishes, started by ``start(run)``, with at most
    IN_FLIGHT started and unfinished: a sweep of a million runs holds a thousand scenarios, not all.
    A run whose error ``gone`` says is the workers' end (not the run's) ends the sweep, the rows
    done kept in ``rows``."""
    finished: queue.SimpleQueue = queue.SimpleQueue()  # filled by the futures' callbacks, in their threads
    waiting = iter(todo)

    def launch(count: int) -> int:
        started = 0
        for i in itertools.islice(waiting, count):
            start(i).add_done_callback(functools.partial(_put, finished, i))
            started += 1
        return started

    running = launch(IN_FLIGHT)
    while running:
        i, future = finished.get()
        yield i, _outcome(future, gone, rows)
        running += launch(1) - 1


def _drop_torn_row(path: Path) -> None:
    """Cut a last row that a kill left without its line end: that run is run again."""
    with open_appending(path, "rb+", what="a sweep's runs.csv") as file:
        data = file.read()
        if data and not data.endswith(b"\n"):
            file.truncate(data.rfind(b"\n") + 1)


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
        with writing(path) as temporary, open(temporary, "w", newline="") as file:
            writer = csv.DictWriter(file, fieldnames=reader.fieldnames or [])
            writer.writeheader()
            writer.writerows(kept)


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
    guard: Callable[[], AbstractContextManager[Any]] = contextlib.nullcontext,
    gone: Gone | None = None,
) -> Path:
    """Run every run of ``sweep`` not yet in ``folder/runs.csv``, appending rows as runs finish.

    The first run is bound to the FMUs first, so that a key the FMUs do not have is one error
    before anything runs, not a sweep of invalid rows. With ``share`` (workers that may not see
    this machine's files), the runs carry a :class:`~wip_fmu.study.parcel.Parcel` of every file they
    read, shared once. ``guard()`` holds that check here (a deadline: it runs FMUs in this process)."""
    runs = sweep.runs()
    try:
        with guard():
            fmus, files = _files_read(sweep, runs if share else runs[:1], fmu_dir)
    except ScenarioError as error:
        raise SweepError(f"{sweep.path}: the first run does not make a valid scenario: {error}") from None
    check_folder(folder)
    folder.mkdir(parents=True, exist_ok=True)
    with _exclusive(folder):
        branch = None
        if sweep.branch_at is not None:
            from .branching import common_start

            with guard():
                branch = common_start(sweep, sweep.branch_at, fmu_dir, folder)
            files = [*files, Path(branch[0])]
        shared = None if share is None else share(pack(fmu_dir, fmus, files))
        return _execute(sweep, runs, folder, fmu_dir, submit, progress, shared, gone, branch)


def _files_read(sweep: Sweep, runs: list[dict[str, float | str]], fmu_dir: Path) -> tuple[list[Path], list[Path]]:
    """(the FMUs, the other files) the runs read: those of the first run and of one run per other
    choice of the swept strings (a number never names a file); binding the first run raises its
    ScenarioError, another run that does not bind is left to its own row."""
    from ..scenario import bind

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
    with open_lock(folder / LOCK) as lock:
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


def _execute(sweep, runs, folder, fmu_dir, submit, progress, shared, gone, branch=None) -> Path:  # noqa: ANN001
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
        with writing(definition) as temporary:
            temporary.write_text(json.dumps(record, indent=1) + "\n")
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
        return (document, str(sweep.scenario), str(fmu_dir), sweep.reference, shared, branch)

    with open_appending(folder / RUNS, "a", what="a sweep's runs.csv", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=columns)  # a value without a column is an error
        if new_file:
            writer.writeheader()
        finished = len(done)
        if progress:
            progress(finished, len(runs))
        lost_first = 0  # lost runs before any other came back
        for i, outcome in _completed(todo, lambda i: submit(run_one, *arguments(i)), gone, folder / RUNS):
            if outcome["status"] == OUT_OF_MEMORY:  # every further run would fail the same way
                raise MachineError(
                    f"{folder / RUNS}: the machine ran out of memory in run {i} ({outcome['message']}); the "
                    f"{finished} rows done are kept, and the sweep run again with more memory goes on from them"
                )
            row = {"run": i, **runs[i], **outcome}
            writer.writerow({k: ("" if v is None else v) for k, v in row.items()})
            file.flush()
            finished += 1
            if progress:
                progress(finished, len(runs))
            lost_first = lost_first + 1 if outcome["status"] == LOST and lost_first == finished - len(done) - 1 else 0
            if lost_first and lost_first >= min(FIRST_LOST, len(todo)):
                raise WorkersLostError(
                    f"the workers of the first {lost_first} runs all died ({outcome['message']}): every run would be "
                    f"lost. A script that runs a sweep needs its own code under 'if __name__ == \"__main__\":' "
                    f"(each worker imports it); the rows are in {folder / RUNS}, and a rerun runs these again"
                )
    return folder / RUNS


def run_sweep(
    sweep: str | Path | Sweep, output: str | Path, fmus: str | Path | None = None, workers: int | None = None
) -> list[dict[str, str]]:
    """Run every run of ``sweep`` (a sweep file, or one loaded) not yet in ``output`` on local
    worker processes (``workers``, default one per core) and return the rows of its runs.csv; the
    FMUs from ``fmus``, else the sweep's, else those built wherever wip-fmu is installed."""
    from ..build import current_fmus
    from .sweep_file import load
    from .workers import local

    loaded = sweep if isinstance(sweep, Sweep) else load(sweep)
    fmu_dir = Path(fmus or loaded.fmus or current_fmus(loaded.fmi))
    with local(workers, len(loaded.runs())) as pool:
        execute(loaded, Path(output), fmu_dir, pool.submit, None, pool.share, gone=pool.gone)
    return sorted(read_rows(Path(output)), key=lambda row: int(row["run"]))
