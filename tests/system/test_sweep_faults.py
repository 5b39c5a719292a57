"""Faults around a sweep: a second sweep into a busy folder, a torn record or row after a kill,
workers that outlive a killed sweep (issue: bad input)."""

from __future__ import annotations

import csv
import fcntl
import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from wip_fmu.study import sweep as sweeps
from wip_fmu.study import sweep_file as sweep_files

SCENARIO = Path(__file__).parents[2] / "scenarios" / "paper.toml"


def sweep_file(tmp_path: Path, stops: list[float], step: float = 1e-3) -> Path:
    path = tmp_path / "sweep.toml"
    path.write_text(
        f'scenario = "{SCENARIO}"\n[[parameter]]\nkey = "simulation.stop"\nvalues = {stops}\n'
        f'[[parameter]]\nkey = "simulation.step"\nvalues = [{step}]\n'
    )
    return path


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return next(iter(fmus.values())).parent


def test_a_second_sweep_into_a_busy_folder_is_refused(tmp_path, fmu_dir):
    out = tmp_path / "out"
    out.mkdir()
    with open(out / sweeps.LOCK, "a+") as held:  # the first sweep holds the folder
        fcntl.flock(held, fcntl.LOCK_EX)
        held.write("pid 12345\n")
        held.flush()
        with pytest.raises(sweep_files.SweepError, match=r"a sweep is running into this folder \(pid 12345\)"):
            sweeps.execute(sweep_files.load(sweep_file(tmp_path, [0.01])), out, fmu_dir, lambda *a: None)
    assert not (out / sweeps.RUNS).exists()


def test_an_empty_record_is_one_line(tmp_path, fmu_dir):
    out = tmp_path / "out"
    out.mkdir()
    (out / sweeps.DEFINITION).write_text("")  # a kill while it was written
    with pytest.raises(sweep_files.SweepError, match="not a sweep record"):
        sweeps.execute(sweep_files.load(sweep_file(tmp_path, [0.01])), out, fmu_dir, lambda *a: None)


def test_a_torn_last_row_is_run_again_on_resume(tmp_path, fmu_dir):
    path, out = sweep_file(tmp_path, [0.01, 0.02]), tmp_path / "out"
    with ThreadPoolExecutor(1) as pool:
        sweeps.execute(sweep_files.load(path), out, fmu_dir, pool.submit)
    text = (out / sweeps.RUNS).read_text()
    (out / sweeps.RUNS).write_text(text[: text.rindex("\n", 0, -1) + 12])  # the last row cut mid-line
    with ThreadPoolExecutor(1) as pool:
        sweeps.execute(sweep_files.load(path), out, fmu_dir, pool.submit)
    with open(out / sweeps.RUNS, newline="") as file:
        rows = list(csv.DictReader(file))
    assert sorted(int(r["run"]) for r in rows) == [0, 1] and all(r["status"] == "completed" for r in rows)


def test_a_sweep_killed_before_its_first_row_resumes(tmp_path, fmu_dir):
    """Killed after runs.csv was made, before its header was written: the file is empty; the rerun
    writes the header and every row (it read the first row as a header: KeyError 'fell')."""
    path, out = sweep_file(tmp_path, [0.01, 0.02]), tmp_path / "out"
    with ThreadPoolExecutor(1) as pool:
        sweeps.execute(sweep_files.load(path), out, fmu_dir, pool.submit)
    (out / sweeps.RUNS).write_text("")
    with ThreadPoolExecutor(1) as pool:
        sweeps.execute(sweep_files.load(path), out, fmu_dir, pool.submit)
    with open(out / sweeps.RUNS, newline="") as file:
        rows = list(csv.DictReader(file))
    assert sorted(int(r["run"]) for r in rows) == [0, 1] and all(r["fell"] == "False" for r in rows)


def children(pid: int) -> set[int]:
    found = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.add(int(entry.name))
    return found


@pytest.mark.slow
@pytest.mark.killed_workers  # a killed worker leaves its unpacked FMUs
@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc to find the workers")
def test_workers_end_with_a_killed_sweep(tmp_path, fmu_dir):
    path = sweep_file(tmp_path, [5.0, 5.1, 5.2, 5.3], step=1e-4)  # long enough to be killed mid-run
    command = [sys.executable, "-m", "wip_fmu.cli", "sweep", str(path), "-o", str(tmp_path / "out")]
    sweep = subprocess.Popen([*command, "--fmus", str(fmu_dir), "--workers", "2", "-q"])
    try:
        deadline = time.monotonic() + 60
        workers: set[int] = set()
        while time.monotonic() < deadline and len(workers) < 2:
            workers = {w for w in children(sweep.pid) if "python" in Path(f"/proc/{w}/comm").read_text()}
            time.sleep(0.2)
        assert workers, "the sweep started no workers"
        time.sleep(1.0)
        os.kill(sweep.pid, signal.SIGKILL)
        sweep.wait(10)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and any(Path(f"/proc/{w}").exists() for w in workers):
            time.sleep(0.2)
        alive = [
            w
            for w in workers
            if Path(f"/proc/{w}").exists() and "Z" not in Path(f"/proc/{w}/stat").read_text().split()[2]
        ]
        assert not alive, f"workers {alive} outlived the sweep"
    finally:
        if sweep.poll() is None:
            sweep.kill()


ROOT = Path(__file__).parents[2]
SCRIPT = """\
import sys

import wip_fmu

{guard}rows = wip_fmu.run_sweep(sys.argv[1], sys.argv[2], workers=2)
{indent}print(len(rows), sorted({{row["status"] for row in rows}}))
"""


@pytest.mark.slow
@pytest.mark.parametrize("guarded", [False, True])
def test_the_api_pages_sweep_script_works_guarded_and_stops_at_once_unguarded(fmus, tmp_path, guarded):
    """docs/api.md's script, its sweep a small one: with the `__main__` guard the rows come back;
    without it every worker dies as it starts (each imports the script) and the sweep stops at the
    third lost run, saying what to add, instead of writing a lost row for every run."""
    sweep = tmp_path / "small.toml"
    sweep.write_text(
        f'scenario = "{ROOT / "scenarios" / "paper.toml"}"\nmode = "grid"\nfmus = "{fmus["WipPlant"].parent}"\n'
        '[[parameter]]\nkey = "simulation.stop"\nvalues = [0.01, 0.02, 0.03, 0.04, 0.05, 0.06]\n'
    )
    script = tmp_path / "script.py"
    guard, indent = ('if __name__ == "__main__":\n    ', "    ") if guarded else ("", "")
    script.write_text(SCRIPT.format(guard=guard, indent=indent))
    done = subprocess.run(
        [sys.executable, str(script), str(sweep), str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    if guarded:
        assert done.returncode == 0 and done.stdout.split()[0] == "6", done.stderr[-2000:]
    else:
        assert done.returncode != 0
        last = done.stderr.strip().splitlines()[-1]
        assert "the workers of the first 3 runs all died" in last and 'if __name__ == "__main__":' in last, last


def test_a_run_out_of_memory_stops_the_sweep_its_rows_kept_and_a_rerun_does_it(tmp_path, fmu_dir, monkeypatch):
    """The second run raises MemoryError in its worker (the machine's limit, not the run's): the
    sweep stops with a MachineError (exit 74) that names runs.csv and the run, writes no row for it
    (an `invalid` row would be taken as done by a resume), keeps the first; a rerun does the rest."""
    from wip_fmu.errors import MachineError

    path, out = sweep_file(tmp_path, [0.01, 0.02, 0.03]), tmp_path / "out"
    real = sweeps.execute_run

    def short_of_memory(setup, **kwargs):
        if setup.settings.stop == 0.02:
            raise MemoryError("Unable to allocate 10.0 MiB for an array")
        return real(setup, **kwargs)

    monkeypatch.setattr(sweeps, "execute_run", short_of_memory)
    monkeypatch.setattr(sweeps, "IN_FLIGHT", 1)  # one run at a time: the order is the sweep's
    expected = r"runs\.csv: the machine ran out of memory in run 1 \(MemoryError: Unable to allocate"
    with ThreadPoolExecutor(1) as pool, pytest.raises(MachineError, match=expected):
        sweeps.execute(sweep_files.load(path), out, fmu_dir, pool.submit)
    with open(out / sweeps.RUNS, newline="") as file:
        assert [r["status"] for r in csv.DictReader(file)] == ["completed"]
    monkeypatch.setattr(sweeps, "execute_run", real)
    with ThreadPoolExecutor(1) as pool:
        sweeps.execute(sweep_files.load(path), out, fmu_dir, pool.submit)
    with open(out / sweeps.RUNS, newline="") as file:
        rows = list(csv.DictReader(file))
    assert sorted(int(r["run"]) for r in rows) == [0, 1, 2] and all(r["status"] == "completed" for r in rows)


def test_a_worker_that_cannot_map_a_library_is_out_of_memory_not_lost():
    """A worker's end by an ImportError for want of address space (what ulimit -v gave here):
    out of memory, which stops the sweep, not a lost row that a rerun would try again at once."""
    from concurrent.futures import Future

    future: Future = Future()
    future.set_exception(ImportError("libgfortran-8f1e9814.so.5.0.0: failed to map segment from shared object"))
    assert sweeps._outcome(future)["status"] == sweeps.OUT_OF_MEMORY
    other: Future = Future()
    other.set_exception(ImportError("No module named 'wip_fmu'"))
    assert sweeps._outcome(other)["status"] == sweeps.LOST


@pytest.mark.slow
def test_a_sweep_under_a_too_small_address_space_is_one_line_exit_74(tmp_path, fmu_dir):
    """ulimit -v 300,000 kB (the workers died loading scipy there, and the pool restarted them without
    end; at 250,000 kB its threads could not start): one line before any worker starts, exit 74."""
    import resource

    path, out = sweep_file(tmp_path, [0.01, 0.02]), tmp_path / "out"

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (300_000 * 1024, resource.RLIM_INFINITY))

    done = subprocess.run(
        [sys.executable, "-m", "wip_fmu.cli", "sweep", str(path), "-o", str(out), "--fmus", str(fmu_dir)],
        capture_output=True, text=True, preexec_fn=limit, timeout=120,
    )  # fmt: skip
    assert done.returncode == 74, done.stderr[-2000:]
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "the address-space limit (ulimit -v) is 300000 kB" in lines[0], done.stderr
