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

import pytest

LONG = '[simulation]\nstop = 60.0\nstep = 1e-4\n'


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
