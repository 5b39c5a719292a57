"""`wip-fmu run --realtime`: the run keeps to the wall clock, says how well in summary.json,
changes no number, ends cleanly on Ctrl-C with the results so far, and refuses a bad --speed."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from wip_fmu.cli import main

PAPER = Path(__file__).parents[2] / "scenarios" / "paper.toml"


def run(fmus, out: Path, *options: str) -> tuple[int, float]:
    started = time.perf_counter()
    code = main(["run", str(PAPER), "-o", str(out), "-q", "--fmus", str(fmus["WipPlant"].parent), *options])
    return code, time.perf_counter() - started


@pytest.mark.slow
def test_a_2_s_run_at_speed_1_takes_2_s_and_its_statistics_agree(fmus, tmp_path):
    """What no load can change: the run cannot end before its last point is due, and its
    statistics agree with each other and with its wall time (how early the points came is the
    machine's: benchmarks measure it, a test does not)."""
    _, wall = run(fmus, tmp_path / "paced", "--stop", "2", "--step", "1e-3", "--realtime")
    summary = json.loads((tmp_path / "paced" / "summary.json").read_text())
    pacing = summary["pacing"]
    assert summary["status"] == "completed" and pacing["points"] == 2000 and pacing["speed"] == 1.0
    # the last point is due 2 s after the first step began: the run cannot end sooner
    assert summary["wall_time"] >= 2.0 and wall >= summary["wall_time"]
    early = pacing["points"] - pacing["late"]
    assert 0 <= early <= pacing["points"]
    # a point waits at most one step for its time, and all the waits fit in the run
    assert 0.0 <= pacing["mean_slack"] <= 1e-3 and pacing["mean_slack"] * early <= summary["wall_time"]
    assert 0.0 <= pacing["p99_lateness"] <= pacing["max_lateness"] <= summary["wall_time"]


def test_pacing_changes_no_number(fmus, tmp_path):
    run(fmus, tmp_path / "free", "--stop", "0.5")
    run(fmus, tmp_path / "paced", "--stop", "0.5", "--realtime", "--speed", "20")
    free, paced = ((tmp_path / name / "results.csv").read_bytes() for name in ("free", "paced"))
    assert free == paced
    assert json.loads((tmp_path / "free" / "summary.json").read_text())["pacing"] is None
    assert json.loads((tmp_path / "paced" / "summary.json").read_text())["pacing"]["speed"] == 20.0


@pytest.mark.parametrize(
    "options, message",
    [
        (["--realtime", "--speed", "0"], "--speed: must be a finite number > 0"),
        (["--realtime", "--speed", "-2"], "--speed: must be a finite number > 0"),
        (["--realtime", "--speed", "nan"], "--speed: must be a finite number > 0"),
        (["--speed", "2"], "--speed: paces a run to the wall clock: give --realtime too"),
        # a wall time the clock cannot hold (sleep overflowed)
        (["--realtime", "--speed", "1e-300"], "--speed: 1e-300 makes the run's 10 s last 1e+301 s of wall time"),
    ],
)
def test_a_bad_speed_is_one_line_and_nothing_runs(fmus, tmp_path, capsys, options, message):
    code, _ = run(fmus, tmp_path / "out", *options)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and message in err[0], err
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_ctrl_c_ends_a_realtime_run_with_the_results_so_far(fmus, tmp_path):
    out = tmp_path / "out"
    command = [sys.executable, "-m", "wip_fmu.cli", "run", str(PAPER), "-o", str(out), "-q", "--realtime"]
    command += ["--stop", "30", "--step", "1e-3", "--fmus", str(fmus["WipPlant"].parent)]
    env = {**os.environ, "TMPDIR": str(tmp_path)}
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    time.sleep(3.0)  # bound, and about two simulated seconds paced
    process.send_signal(signal.SIGINT)
    stdout, err = process.communicate(timeout=30)
    assert process.returncode == 130, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and not summary["complete"]
    assert summary["message"] == "stopped by SIGINT" and 0.5 < summary["stop_time"] < 3.0
    rows = (out / "results.csv").read_text().splitlines()
    assert float(rows[-1].split(",")[0]) == pytest.approx(summary["stop_time"])
    assert "interrupted at t = " in stdout
    # an interrupted run says nothing of its expectations: each not judged, none failed
    assert "FAIL" not in stdout and "skip: does not fall (not judged: the run was interrupted" in stdout


@pytest.mark.slow
def test_ctrl_c_ends_a_run_paced_so_slowly_its_next_point_is_hours_away(fmus, tmp_path):
    """At --speed 1e-6 the first 1 ms step is due 17 minutes after the start: SIGINT noted while
    the pacer waits for it ends the run there (the wait sleeps WAKE at most between two looks)."""
    out = tmp_path / "out"
    command = [sys.executable, "-m", "wip_fmu.cli", "run", str(PAPER), "-o", str(out), "-q", "--realtime"]
    command += ["--speed", "1e-6", "--stop", "1", "--step", "1e-3", "--fmus", str(fmus["WipPlant"].parent)]
    env = {**os.environ, "TMPDIR": str(tmp_path)}
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    time.sleep(3.0)  # the run bound and waiting for its first point
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)  # within a WAKE of the signal, on any machine; not 17 minutes
    assert process.returncode == 130, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["message"] == "stopped by SIGINT"
