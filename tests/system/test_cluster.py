"""Sweeps on workers that see none of the client's files (issue: cluster scale): the runs carry a
parcel of what they read, checked on the worker; a worker that dies costs only its run."""

import csv
import os
import shutil
import signal
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from wip_fmu.study import parcel as parcels
from wip_fmu.study import parcel_plugin, sweep_file, workers
from wip_fmu.study import sweep as sweeps

pytestmark = pytest.mark.interop

ROOT = Path(__file__).parents[2]
SWEEP = """
scenario = "client/rough_road.toml"

[[parameter]]
key = "initial.theta_b"
values = [-0.1745, -0.1, 0.05, 0.1]

[[parameter]]
key = "simulation.stop"
values = [2.5]

[[parameter]]
key = "simulation.step"
values = [1e-3]
"""
distributed = pytest.importorskip("dask.distributed")


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return next(iter(fmus.values())).parent


def client_files(tmp_path, fmu_dir):
    """A client's folder: the FMUs, a scenario with a CSV table, a sweep over it."""
    client = tmp_path / "client"
    shutil.copytree(fmu_dir, client / "fmus")
    shutil.copy(ROOT / "scenarios" / "rough_road.toml", client)
    shutil.copytree(ROOT / "scenarios" / "data", client / "data")
    (tmp_path / "sweep.toml").write_text(SWEEP)
    return client


def rows_of(folder):
    with open(folder / "runs.csv", newline="") as file:
        rows = sorted(csv.DictReader(file), key=lambda r: int(r["run"]))
    return [{k: v for k, v in row.items() if k != "wall_time"} for row in rows]


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as c:
        with distributed.Client(c) as client:
            yield client


def test_workers_that_see_none_of_the_files_give_the_local_rows(tmp_path, fmu_dir, cluster):
    client = client_files(tmp_path, fmu_dir)
    sweep = sweep_file.load(tmp_path / "sweep.toml")
    with ThreadPoolExecutor(2) as pool:
        sweeps.execute(sweep, tmp_path / "local", client / "fmus", pool.submit)
    shared = []

    def share(parcel):
        shared.append(parcel)
        shutil.rmtree(client)  # from here on, the client's FMUs and table exist nowhere but in the parcel
        return parcel_plugin.share(cluster, parcel)

    def submit(fn, *args):
        return cluster.submit(fn, *args, pure=False)

    sweeps.execute(sweep, tmp_path / "dask", tmp_path / "client" / "fmus", submit, None, share)
    rows = rows_of(tmp_path / "dask")
    assert [r["status"] for r in rows] == ["completed"] * 4 and rows == rows_of(tmp_path / "local")
    (parcel,) = shared
    assert set(parcel.fmus) == {"WipPlant.fmu", "WipObserver.fmu", "WipController.fmu"}
    assert [Path(p).name for p in parcel.files] == ["rider_lean.csv"]


def test_a_parcel_is_checked_on_the_worker(tmp_path, fmu_dir):
    client = client_files(tmp_path, fmu_dir)
    parcel = parcels.pack(client / "fmus", [client / "fmus" / "WipPlant.fmu"], [client / "data" / "rider_lean.csv"])
    folder, located = parcels.unpack(parcel, tmp_path / "cache")
    assert (folder / "WipPlant.fmu").read_bytes() == (client / "fmus" / "WipPlant.fmu").read_bytes()
    table = located[(client / "data" / "rider_lean.csv").resolve()]
    assert table.read_bytes() == (client / "data" / "rider_lean.csv").read_bytes()
    # a file changed on the worker's disk is refused, naming it (a new process checks again)
    parcels._unpacked.clear()
    table.write_bytes(b"time,x\n0,1\n")
    with pytest.raises(parcels.ParcelError, match="rider_lean.csv: not the client's file"):
        parcels.unpack(parcel, tmp_path / "cache")
    # and so is a worker with another wip-fmu
    other = parcels.Parcel("0.0.1", parcel.fmus, parcel.files, parcel.contents)
    with pytest.raises(parcels.ParcelError, match="this worker has wip-fmu .*, the client 0.0.1"):
        parcels.unpack(other, tmp_path / "cache")
    row = sweeps.run_one({}, str(client / "rough_road.toml"), str(client / "fmus"), False, other)
    assert row["status"] == "invalid" and "the client 0.0.1" in row["message"]


def run_or_die(document, *args):
    """A run whose worker process dies (theta_b = 0.05), else the run."""
    if document["initial"]["theta_b"] == 0.05:
        os._exit(1)
    return sweeps.run_one(document, *args)


def test_a_worker_that_dies_costs_only_its_run(tmp_path, fmu_dir):
    client = client_files(tmp_path, fmu_dir)
    sweep = sweep_file.load(tmp_path / "sweep.toml")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as c:
        with distributed.Client(c) as cluster:

            def submit(fn, *args):
                return cluster.submit(run_or_die, *args, pure=False, retries=0)

            share = lambda parcel: parcel_plugin.share(cluster, parcel)  # noqa: E731
            sweeps.execute(sweep, tmp_path / "out", client / "fmus", submit, None, share)
    rows = rows_of(tmp_path / "out")
    assert [r["status"] for r in rows] == ["completed", "completed", sweeps.LOST, "completed"]
    assert "the run's worker was lost (KilledWorker" in rows[2]["message"]


def run_or_die_local(document, *args):
    """On local workers: a run whose process is killed each time (theta_b = 0.05), one whose process
    dies the first time only (theta_b = 0.1, marked in $WIP_TEST_MARKS), else the run."""
    theta_b = document["initial"]["theta_b"]
    if theta_b == 0.05:
        os.kill(os.getpid(), signal.SIGKILL)
    mark = Path(os.environ["WIP_TEST_MARKS"]) / "died_once"
    if theta_b == 0.1 and not mark.exists():
        mark.touch()
        os._exit(3)
    return sweeps.run_one(document, *args)


def test_a_local_worker_that_dies_costs_only_its_run(tmp_path, fmu_dir, monkeypatch):
    """Python's own process pool breaks when a worker dies and fails every unfinished run; the
    local workers give a dead worker's run one more try on a fresh process, then a lost row."""
    client = client_files(tmp_path, fmu_dir)
    monkeypatch.setenv("WIP_TEST_MARKS", str(tmp_path))
    sweep = sweep_file.load(tmp_path / "sweep.toml")
    with workers.local(2) as pool:
        submit = lambda fn, *args: pool.submit(run_or_die_local, *args)  # noqa: E731
        sweeps.execute(sweep, tmp_path / "out", client / "fmus", submit)
    rows = rows_of(tmp_path / "out")
    assert [r["status"] for r in rows] == ["completed", "completed", sweeps.LOST, "completed"]
    assert rows[2]["message"] == (
        "the run's worker was lost (ProcessExpired: Abnormal termination, killed by signal 9 (Killed))"
    )
    assert (tmp_path / "died_once").exists()  # run 3 died once, then completed on a fresh process
    # a rerun into the folder runs the lost run again, and only it
    submitted = []
    with ThreadPoolExecutor(1) as pool:
        sweeps.execute(
            sweep, tmp_path / "out", client / "fmus", lambda fn, *a: submitted.append(a) or pool.submit(fn, *a)
        )
    assert [a[0]["initial"]["theta_b"] for a in submitted] == [0.05]
    assert [r["status"] for r in rows_of(tmp_path / "out")] == ["completed"] * 4


def _free_port() -> int:
    import socket

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.mark.slow
@pytest.mark.killed_workers  # a killed worker leaves its unpacked FMUs
def test_a_scheduler_that_dies_mid_sweep_leaves_the_rows_done_and_one_line(fmu_dir, tmp_path):
    """kill -9 of the scheduler after the first rows: the sweep ends with one line and exit 1 (no
    asyncio tracebacks), every row written is a whole run (none 'lost'), and it can resume."""
    import subprocess
    import sys
    import time

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    bin_dir = Path(sys.executable).parent
    scheduler = subprocess.Popen(
        [str(bin_dir / "dask"), "scheduler", "--port", str(port), "--no-dashboard"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    worker = subprocess.Popen(
        [str(bin_dir / "dask"), "worker", address, "--nworkers", "1", "--nthreads", "1", "--no-dashboard"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        values = ", ".join(f"{-0.17 + 0.01 * i:.2f}" for i in range(16))
        sweep = tmp_path / "s.toml"
        sweep.write_text(
            f'scenario = "{ROOT / "scenarios" / "paper.toml"}"\nmode = "grid"\n'
            f'[[parameter]]\nkey = "initial.theta_b"\nvalues = [{values}]\n'
            '[[parameter]]\nkey = "simulation.step"\nvalues = [1e-3]\n'
        )
        out = tmp_path / "out"
        command = [sys.executable, "-m", "wip_fmu.cli", "sweep", str(sweep), "-o", str(out), "-q"]
        command += ["--scheduler", address, "--fmus", str(fmu_dir)]
        time.sleep(3)  # the scheduler and its worker up
        running = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and running.poll() is None:
            rows = (out / "runs.csv").read_text().splitlines()[1:] if (out / "runs.csv").is_file() else []
            if len(rows) >= 2:
                break
            time.sleep(0.2)
        scheduler.kill()
        _, err = running.communicate(timeout=120)
        assert running.returncode == 1, err[-2000:]
        lines = err.strip().splitlines()
        assert len(lines) == 1 and "went away" in lines[0] and "Traceback" not in err, err[-2000:]
        with open(out / "runs.csv", newline="") as file:
            statuses = [row["status"] for row in csv.DictReader(file)]
        assert 2 <= len(statuses) < 16 and set(statuses) == {"completed"}, statuses
    finally:
        for process in (worker, scheduler):
            process.kill()
            process.wait()
