"""Results on disk: ``results.csv`` (time and ``component.variable`` columns) and ``summary.json``.

Both files are written to temporary names and moved into place together: the folder is checked
before the run (:func:`check_folder`), and if the second move fails the first is undone, so a
folder holds the earlier pair or the new one, never half of each.
"""

from __future__ import annotations

import fcntl
import hashlib
import io
import json
import os
import platform
import warnings
from dataclasses import asdict
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .analysis import Verdict
from .cosim.master import Result
from .cosim.recording import release
from .errors import InputError
from .locations import folder_problem
from .scenario import Setup

RESULTS = "results.csv"
SUMMARY = "summary.json"
LOCK = ".results.lock"


class ResultsError(InputError):
    """A results file that cannot be read: one line naming the file and the reason."""


def versions() -> dict[str, str]:
    found = {"wip-fmu": __version__, "python": platform.python_version(), "platform": platform.platform()}
    for package in ("fmpy", "pythonfmu", "numpy", "scipy"):
        try:
            found[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            found[package] = "not installed"
    return found


def summary(setup: Setup, result: Result, metrics: dict[str, Any], verdicts: list[Verdict], wall_time: float) -> dict:
    """What ``summary.json`` holds: how the run ended, its numbers and verdicts, and what produced it."""
    scenario = setup.scenario
    return {
        "status": result.status,
        "complete": result.complete,
        "message": result.message,
        "stop_time": result.stop_time,
        "passed": all(v.passed for v in verdicts),
        "expectations": verdicts,
        "metrics": metrics,
        "wall_time": wall_time,
        "scenario": {
            "name": scenario.name,
            "file": scenario.path.resolve(),
            "sha256": hashlib.sha256(scenario.path.read_bytes()).hexdigest(),
            "description": scenario.description,
            "settings": asdict(setup.settings),
            "document": scenario.document,
        },
        "fmus": {
            c.name: {
                "file": c.fmu.resolve(),
                "model": setup.system.interfaces[c.name].model_name,
                "guid": result.guids.get(c.name),
            }
            for c in setup.system.components
        },
        "versions": versions(),
    }


#: rows formatted at a time when a table is written (its text never all in memory at once)
CHUNK_ROWS = 20_000


def write_csv(file, columns: list[str], data: np.ndarray | list[np.ndarray]) -> str:  # noqa: ANN001 - binary file
    """Write the table to ``file`` in chunks of rows; its sha256. ``data`` may be blocks of
    columns side by side (2-D arrays of the same rows), so that they are never stacked whole."""
    blocks = [data] if isinstance(data, np.ndarray) else list(data)
    digest = hashlib.sha256()

    def put(chunk: bytes) -> None:
        digest.update(chunk)
        file.write(chunk)

    put((",".join(columns) + "\n").encode())
    for start in range(0, len(blocks[0]), CHUNK_ROWS):
        buffer = io.StringIO()
        rows = np.column_stack([block[start : start + CHUNK_ROWS] for block in blocks])
        for block in blocks:
            release(block)  # a long run's rows are mapped from a file: read once, then given back
        np.savetxt(buffer, rows, delimiter=",", fmt="%.12g")
        put(buffer.getvalue().encode())
    return digest.hexdigest()


def check_folder(folder: Path) -> None:
    """Refuse, before anything runs, an output folder where the result pair cannot be written."""
    problem = folder_problem(folder, (RESULTS, SUMMARY, LOCK), "result")
    if problem:
        raise ResultsError(problem)


def write(
    folder: Path,
    columns: list[str],
    data: np.ndarray | list[np.ndarray],
    summary: dict[str, Any],
) -> tuple[Path, Path]:
    """Write ``results.csv`` and ``summary.json`` into ``folder``; the summary records the table's sha256."""
    check_folder(folder)
    folder.mkdir(parents=True, exist_ok=True)
    targets = (folder / RESULTS, folder / SUMMARY)
    temporary = [target.with_name(f".{target.name}.{os.getpid()}.tmp") for target in targets]
    previous = folder / f".{RESULTS}.{os.getpid()}.previous"
    lock = open(folder / LOCK, "a")  # noqa: SIM115 - held to the end of the moves
    fcntl.flock(lock, fcntl.LOCK_EX)  # two runs into one folder: one pair moves in after the other
    try:
        with open(temporary[0], "wb") as file:
            sha256 = write_csv(file, columns, data)
        rows = len(data if isinstance(data, np.ndarray) else data[0])
        summary = {**summary, "results": {"file": RESULTS, "rows": rows, "sha256": sha256}}
        temporary[1].write_text(json.dumps(summary, indent=2, default=_json_default) + "\n")
        had_table = targets[0].is_file()
        if had_table:
            os.link(targets[0], previous)  # the earlier table, to put back if the summary cannot move
        os.replace(temporary[0], targets[0])
        try:
            os.replace(temporary[1], targets[1])
        except OSError:
            if had_table:
                os.replace(previous, targets[0])
            else:
                targets[0].unlink(missing_ok=True)
            raise
    finally:
        for path in (*temporary, previous):
            path.unlink(missing_ok=True)
        lock.close()
    return targets


def _json_default(value: Any) -> Any:
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Verdict):
        return asdict(value)
    raise TypeError(f"cannot write {type(value).__name__} to JSON")


def read(path: Path) -> dict[str, np.ndarray]:
    """A ``results.csv`` as column name -> values."""
    try:
        with open(path) as file:
            header = file.readline().strip().split(",")
            with warnings.catch_warnings():
                warnings.simplefilter("error")  # numpy warns of a table without rows: that is our error
                data = np.loadtxt(file, delimiter=",", ndmin=2)
    except UserWarning:
        raise ResultsError(f"{path}: not a results table: no rows under the header") from None
    except FileNotFoundError:
        raise ResultsError(f"{path}: no such results file") from None
    except (OSError, ValueError, UnicodeDecodeError) as error:
        raise ResultsError(f"{path}: not a results table: {error}") from None
    if header[:1] != ["time"] or data.shape[1] != len(header):
        raise ResultsError(f"{path}: not a results table: need a 'time' column first and one name per column")
    return {name: data[:, i] for i, name in enumerate(header)}


def load_summary(results_csv: Path) -> dict[str, Any] | None:
    """The ``summary.json`` beside a results table, if there is one that can be read."""
    try:
        return json.loads((results_csv.parent / SUMMARY).read_text())
    except (OSError, ValueError):
        return None
