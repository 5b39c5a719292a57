"""Sweeps run for real: local workers, rows for runs that fall or fail, resuming, a Dask cluster."""

import csv
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from wip_fmu.cli import main
from wip_fmu.study import sweep as sweeps
from wip_fmu.study import sweep_file

SCENARIO = Path(__file__).parents[2] / "scenarios" / "paper.toml"
SWEEP = f"""
scenario = "{SCENARIO}"
reference = true

[[parameter]]
key = "controller.u_max"
values = [0.0, 100.0]

[[parameter]]
key = "initial.theta_b"
values = [-0.1745, -0.3]

[[parameter]]
key = "simulation.stop"
values = [1.5]

[[parameter]]
key = "simulation.step"
values = [1e-3]
"""


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return next(iter(fmus.values())).parent


@pytest.fixture()
def sweep_path(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP)
    return path


def rows_of(folder):
    with open(folder / "runs.csv", newline="") as file:
        return sorted(csv.DictReader(file), key=lambda r: int(r["run"]))


@pytest.mark.slow
def test_local_workers_give_a_row_per_run_and_falls_are_rows(sweep_path, fmu_dir, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sweep", str(sweep_path), "-o", str(out), "--fmus", str(fmu_dir), "--workers", "2", "-q"]) == 0
    rows = rows_of(out)
    assert [int(r["run"]) for r in rows] == [0, 1, 2, 3]
    for row in rows:
        if float(row["controller.u_max"]) == 0.0:  # no limit: it holds, and tracks the continuous reference
            assert row["status"] == "completed" and row["fell"] == "False"
            assert float(row["reference_error"]) < 2e-3  # the bound at 1 ms
        else:  # 100 N.m against eq. (32)'s 222 N.m: it falls, and the row says when
            assert row["status"] == "discarded" and row["fell"] == "True"
            assert 0.0 < float(row["stop_time"]) < 1.5 and "reached the ground" in row["message"]
    assert (out / "success_map.png").is_file() and (out / "distributions.png").is_file()
    assert (out / "sweep_lines.png").is_file()  # the first key is a number: a line per value of the other
    assert "4 of 4 runs" in capsys.readouterr().out


def test_a_stopped_sweep_resumes_without_redoing_finished_runs(sweep_path, fmu_dir, tmp_path):
    out = tmp_path / "out"
    sweep = sweep_file.load(sweep_path)
    with ThreadPoolExecutor(1) as pool:
        sweeps.execute(sweep, out, fmu_dir, pool.submit)
    complete = rows_of(out)
    with open(out / "runs.csv") as file:  # as if stopped after two runs
        lines = file.readlines()
    (out / "runs.csv").write_text("".join(lines[:3]))
    submitted = []

    def counting_submit(fn, *args):
        submitted.append(args)
        return pool.submit(fn, *args)

    with ThreadPoolExecutor(1) as pool:
        sweeps.execute(sweep, out, fmu_dir, counting_submit)
    assert len(submitted) == 2
    resumed = rows_of(out)
    assert [r["run"] for r in resumed] == [r["run"] for r in complete]
    assert [r["max_abs_u"] for r in resumed] == [r["max_abs_u"] for r in complete]


def test_another_sweep_in_the_same_folder_is_refused(sweep_path, fmu_dir, tmp_path):
    out = tmp_path / "out"
    with ThreadPoolExecutor(1) as pool:
        sweeps.execute(sweep_file.load(sweep_path), out, fmu_dir, pool.submit)
    sweep_path.write_text(SWEEP.replace("[0.0, 100.0]", "[0.0, 150.0]"))
    with pytest.raises(sweep_file.SweepError, match="holds the runs of another sweep"):
        sweeps.execute(sweep_file.load(sweep_path), out, fmu_dir, lambda *a: None)


def test_a_run_that_fails_is_a_row_and_an_unknown_key_is_one_error(fmu_dir, tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(
        f'scenario = "{SCENARIO}"\n[[parameter]]\nkey = "plant.m_b"\nvalues = [78.2, -5.0]\n'
        '[[parameter]]\nkey = "simulation.stop"\nvalues = [0.05]\n'
    )
    with ThreadPoolExecutor(1) as pool:
        sweeps.execute(sweep_file.load(path), tmp_path / "out", fmu_dir, pool.submit)
    rows = rows_of(tmp_path / "out")
    assert rows[0]["status"] == "completed"
    # the FMU refuses the value when the run is bound, before it runs
    assert rows[1]["status"] == "invalid" and "plant.m_b: " in rows[1]["message"]
    assert "m_b = -5.0 refused" in rows[1]["message"]
    path.write_text(f'scenario = "{SCENARIO}"\n[[parameter]]\nkey = "plant.mass"\nvalues = [1.0]\n')
    assert main(["sweep", str(path), "-o", str(tmp_path / "out2"), "--fmus", str(fmu_dir), "-q"]) == 2
    err = capsys.readouterr().err
    assert "plant.mass" in err and "has no variable 'mass'" in err and err.count("\n") == 1
    assert not (tmp_path / "out2").exists()


@pytest.mark.slow
def test_a_dask_cluster_runs_the_same_sweep(sweep_path, fmu_dir, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    local = tmp_path / "local"
    with ThreadPoolExecutor(2) as pool:
        sweeps.execute(sweep_file.load(sweep_path), local, fmu_dir, pool.submit)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        out = tmp_path / "dask"
        code = main(
            [
                "sweep",
                str(sweep_path),
                "-o",
                str(out),
                "--fmus",
                str(fmu_dir),
                "--scheduler",
                cluster.scheduler_address,
                "-q",
            ]
        )
    assert code == 0
    keys = ["run", "status", "stop_time", "max_abs_u", "reference_error"]
    assert [[r[k] for k in keys] for r in rows_of(out)] == [[r[k] for k in keys] for r in rows_of(local)]


def test_an_interrupted_sweep_keeps_its_finished_rows(sweep_path, fmu_dir, tmp_path):
    """Ctrl-C while waiting: the rows written so far stay; a rerun does only the rest."""
    out = tmp_path / "out"
    sweep = sweep_file.load(sweep_path)

    def interrupted(finished, total):
        if finished == 2:
            raise KeyboardInterrupt

    with ThreadPoolExecutor(1) as pool, pytest.raises(KeyboardInterrupt):
        sweeps.execute(sweep, out, fmu_dir, pool.submit, interrupted)
    assert len(rows_of(out)) == 2
    submitted = []
    with ThreadPoolExecutor(1) as pool:
        sweeps.execute(sweep, out, fmu_dir, lambda fn, *a: submitted.append(a) or pool.submit(fn, *a))
    assert len(submitted) == 2 and len(rows_of(out)) == 4


def test_the_longest_runs_go_first(tmp_path, fmu_dir):
    """Runs are handed out by their number of steps, most first (stop and step swept or not), so
    that the sweep does not end waiting for a long run that started last."""
    path = tmp_path / "sweep.toml"
    path.write_text(
        f'scenario = "{SCENARIO}"\n[[parameter]]\nkey = "simulation.step"\nvalues = [1e-2, 1e-3, 5e-3]\n'
        '[[parameter]]\nkey = "simulation.stop"\nvalues = [0.2, 0.5]\n'
    )
    order = []
    with ThreadPoolExecutor(1) as pool:
        sweeps.execute(
            sweep_file.load(path), tmp_path / "out", fmu_dir, lambda fn, *a: order.append(a[0]) or pool.submit(fn, *a)
        )
    steps = [document["simulation"]["stop"] / document["simulation"]["step"] for document in order]
    assert steps == sorted(steps, reverse=True) and len(steps) == 6
    assert [r["status"] for r in rows_of(tmp_path / "out")] == ["completed"] * 6


def test_a_boolean_parameter_is_swept_by_true_and_false(tmp_path, fmu_dir):
    """controller.authors_v (a fixed Boolean of WipController): each run gets the Boolean itself, not 1.0."""
    path = tmp_path / "sweep.toml"
    path.write_text(
        f'scenario = "{SCENARIO}"\n[[parameter]]\nkey = "controller.authors_v"\nvalues = [true, false]\n'
        '[[parameter]]\nkey = "simulation.stop"\nvalues = [0.5]\n'
        '[[parameter]]\nkey = "simulation.step"\nvalues = [1e-3]\n'
    )
    sent = []
    with ThreadPoolExecutor(1) as pool:
        sweeps.execute(
            sweep_file.load(path), tmp_path / "out", fmu_dir, lambda fn, *a: sent.append(a) or pool.submit(fn, *a)
        )
    assert sorted(a[0]["controller"]["authors_v"] for a in sent) == [False, True]
    rows = rows_of(tmp_path / "out")
    assert [r["controller.authors_v"] for r in rows] == ["True", "False"]
    assert [r["status"] for r in rows] == ["completed"] * 2 and rows[0]["max_abs_u"] != rows[1]["max_abs_u"]


def test_the_time_a_sweep_prints_counts_its_figures(sweep_path, fmu_dir, tmp_path, capsys, monkeypatch):
    """The figures of a large sweep take seconds (a Monte Carlo's took 28 s once): the time printed
    is the whole command's, the figures' share beside it. Drawing is made to take 1.5 s here."""
    import re
    import time

    from wip_fmu.results import sweep_plots

    drawn = sweep_plots.sweep_figures

    def slow(*args, **kwargs):
        time.sleep(1.5)
        return drawn(*args, **kwargs)

    monkeypatch.setattr(sweep_plots, "sweep_figures", slow)
    out = tmp_path / "out"
    assert main(["sweep", str(sweep_path), "-o", str(out), "--fmus", str(fmu_dir), "--workers", "1", "-q"]) == 0
    line = next(line for line in capsys.readouterr().out.splitlines() if "of 4 runs" in line)
    total, figures = map(float, re.search(r"; ([\d.]+) s \(the figures ([\d.]+) s\)", line).groups())
    assert figures >= 1.5 and total >= figures, line
