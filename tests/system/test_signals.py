"""SIGINT and SIGTERM during `wip-fmu run`: the run ends at its next communication point with one
line and 128 + the signal's number, the earlier results pair untouched, nothing left in TMPDIR
(the FMUs' Python runs in the process: a signal raised there would have been an FMU error, and
the interrupted run's pair would have replaced the earlier one)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

LONG = "[simulation]\nstop = 60.0\nstep = 1e-4\n"


def _ctrl_c_as_at_a_terminal() -> None:
    """In the child, before it starts: SIGINT to its default, as at a terminal. A test run started
    in the background of a non-interactive shell has SIGINT ignored, which Python (and so the
    sweep) keeps at its start: its Ctrl-C would never arrive (a CI harness met it)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_ends_the_run_cleanly(fmus, tmp_path, signum):
    scenario = tmp_path / "long.toml"
    scenario.write_text(LONG)
    out, temporary = tmp_path / "out", tmp_path / "tmp"
    temporary.mkdir()
    command = [sys.executable, "-m", "wip_fmu.cli", "run", str(scenario), "-o", str(out), "-q"]
    command += ["--fmus", str(fmus["WipPlant"].parent)]
    env = {**os.environ, "TMPDIR": str(temporary)}
    earlier = subprocess.run([*command, "--stop", "0.01"], capture_output=True, text=True, env=env)
    assert earlier.returncode in (0, 1), earlier.stderr  # exit 1: expectations set for 60 s
    pair = {name: (out / name).read_bytes() for name in ("results.csv", "summary.json")}
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    time.sleep(3.0)  # binding done, the run under way (a signal during the binding ends it as well)
    process.send_signal(signum)
    _, err = process.communicate(timeout=30)
    assert process.returncode == 128 + signum, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "interrupted" in lines[0] and signal.Signals(signum).name in lines[0], err
    assert {name: (out / name).read_bytes() for name in pair} == pair
    assert list(temporary.iterdir()) == []
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == sorted(pair)


@pytest.mark.slow
def test_ctrl_c_in_a_sweep_stops_it_with_only_whole_rows(fmus, tmp_path):
    """Ctrl-C reaches the sweep's whole process group: the workers ignore it, the sweep's process
    stops them; exit 130, one line, every row written is a completed run (none an FMU error from a
    worker's interrupted call), and no process of the group is left."""
    sweep = tmp_path / "s.toml"
    stops = ", ".join(str(5.0 + k) for k in range(40))  # far more than run before the signal
    sweep.write_text(
        f'scenario = "{Path(__file__).parents[2] / "scenarios" / "paper.toml"}"\nmode = "grid"\n'
        f'[[parameter]]\nkey = "simulation.stop"\nvalues = [{stops}]\n'
    )
    command = [sys.executable, "-m", "wip_fmu.cli", "sweep", str(sweep), "-o", str(tmp_path / "out"), "-q"]
    command += ["--workers", "2", "--fmus", str(fmus["WipPlant"].parent)]
    process = subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
        preexec_fn=_ctrl_c_as_at_a_terminal,
    )  # fmt: skip
    runs = tmp_path / "out" / "runs.csv"
    deadline = time.monotonic() + 300.0
    while not (runs.exists() and len(runs.read_text().splitlines()) > 1):  # a first run completed
        assert process.poll() is None and time.monotonic() < deadline, process.communicate()
        time.sleep(0.2)
    os.killpg(process.pid, signal.SIGINT)  # what a terminal's Ctrl-C does
    _, err = process.communicate(timeout=120)  # a busy machine: the pool stops within seconds on a quiet one
    assert process.returncode == 130, err
    assert err.strip().splitlines()[-1].endswith("interrupted"), err
    rows = runs.read_text().splitlines()[1:]
    assert 0 < len(rows) < 40, rows
    assert all(",completed," in row for row in rows), rows
    for _ in range(100):  # nothing of the group is left (a zombie until init reaps it)
        try:
            os.killpg(process.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        pytest.fail("processes of the sweep's group outlived it")
