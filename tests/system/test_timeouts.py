"""An FMU that hangs in doStep: `run --timeout` ends the process with one line and exit 124, its
FMUs' extracted copies removed and the earlier results pair untouched, and so does Ctrl-C (130)
or SIGTERM (143) a second after it; `sweep --timeout` stops the
run's worker and writes a row with status timeout, the other runs go on."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from wip_fmu.build import finish_fmu
from wip_fmu.native import compile_runtime

HERE = Path(__file__).parent


@pytest.fixture(scope="module")
def hang(tmp_path_factory) -> Path:
    from pythonfmu.builder import FmuBuilder

    dest = tmp_path_factory.mktemp("hang")
    draft = dest / "Hang.draft.fmu"
    FmuBuilder.build_FMU(HERE / "hang.py", dest=draft)
    finish_fmu(draft, dest / "Hang.fmu", "Hang", compile_runtime())
    return dest / "Hang.fmu"


def _scenario(folder: Path, hang: Path, stop: float = 0.05) -> Path:
    scenario = folder / "hangs.toml"
    scenario.write_text(f'[simulation]\nstop = {stop}\nstep = 1e-3\n[system.fmus]\nhang = "{hang}"\n')
    return scenario


@pytest.mark.slow
def test_run_timeout_ends_a_hung_run(fmus, hang, tmp_path):
    out, temporary = tmp_path / "out", tmp_path / "tmp"
    temporary.mkdir()
    out.mkdir()
    (out / "results.csv").write_text("earlier\n")
    (out / "summary.json").write_text("{}\n")
    command = [sys.executable, "-m", "wip_fmu.cli", "run", str(_scenario(tmp_path, hang)), "-o", str(out), "-q"]
    command += ["--fmus", str(fmus["WipPlant"].parent), "--timeout", "4"]
    started = time.monotonic()
    done = subprocess.run(
        command, capture_output=True, text=True, timeout=120, env={**os.environ, "TMPDIR": str(temporary)}
    )
    assert done.returncode == 124, done.stderr
    assert time.monotonic() - started < 60
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "timed out after 4 s" in lines[0], done.stderr
    assert (out / "results.csv").read_text() == "earlier\n"
    assert list(temporary.iterdir()) == []


def test_a_bad_timeout_is_one_line(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "wip_fmu.cli", "run", "paper", "--timeout", "-1"], capture_output=True, text=True
    )
    assert done.returncode == 2 and "--timeout -1: must be a number of seconds > 0" in done.stderr


@pytest.mark.slow
def test_sweep_timeout_makes_a_row_of_a_hung_run(fmus, hang, tmp_path):
    """Every run hangs at t = 0.01 s: each is a timeout row, and the sweep ends."""
    sweep = tmp_path / "s.toml"
    sweep.write_text(
        f'scenario = "{_scenario(tmp_path, hang)}"\nmode = "grid"\n'
        '[[parameter]]\nkey = "simulation.stop"\nvalues = [0.05, 0.06]\n'
    )
    out = tmp_path / "out"
    command = [sys.executable, "-m", "wip_fmu.cli", "sweep", str(sweep), "-o", str(out), "-q", "--workers", "2"]
    command += ["--fmus", str(fmus["WipPlant"].parent), "--timeout", "5"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=120)
    rows = (out / "runs.csv").read_text().splitlines()[1:]
    assert len(rows) == 2 and all(",timeout," in row for row in rows), (rows, done.stderr[-2000:])


@pytest.mark.slow
def test_sweep_timeout_ends_a_hang_in_the_check_of_its_base(fmus, hang, tmp_path):
    """The sweep binds its first run in its own process (each FMU takes a step there): an FMU that
    hangs in that step is ended by --timeout too, with one line and exit 124."""
    base = _scenario(tmp_path, hang)
    base.write_text(base.read_text() + "[hang]\nhang_from = 0.0\n")
    sweep = tmp_path / "s.toml"
    sweep.write_text(f'scenario = "{base}"\nmode = "grid"\n[[parameter]]\nkey = "simulation.stop"\nvalues = [0.05]\n')
    command = [sys.executable, "-m", "wip_fmu.cli", "sweep", str(sweep), "-o", str(tmp_path / "out"), "-q"]
    command += ["--fmus", str(fmus["WipPlant"].parent), "--timeout", "4", "--workers", "1"]
    started = time.monotonic()
    done = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert done.returncode == 124 and time.monotonic() - started < 60, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("wip-fmu sweep: timed out after 4 s"), done.stderr
    assert not (tmp_path / "out" / "runs.csv").exists()


@pytest.mark.slow
@pytest.mark.parametrize("signum, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_ctrl_c_ends_a_run_whose_fmu_hangs_within_a_second(fmus, hang, tmp_path, signum, status):
    """No --timeout: the signal is noted, the run never reaches its next point (the FMU's doStep
    hangs), and the process ends GRACE after it: one line, the earlier pair untouched, the FMUs'
    extracted copies removed."""
    out, temporary = tmp_path / "out", tmp_path / "tmp"
    temporary.mkdir()
    out.mkdir()
    (out / "results.csv").write_text("earlier\n")
    command = [sys.executable, "-m", "wip_fmu.cli", "run", str(_scenario(tmp_path, hang)), "-o", str(out), "-q"]
    command += ["--fmus", str(fmus["WipPlant"].parent)]
    process = subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env={**os.environ, "TMPDIR": str(temporary)}
    )
    time.sleep(4.0)  # bound and hung at t = 0.01 s
    process.send_signal(signum)
    _, err = process.communicate(timeout=60)  # on a quiet machine GRACE later; never the hang's hours
    assert process.returncode == status, err
    lines = err.strip().splitlines()
    assert (
        len(lines) == 1
        and "no communication point came within 1 s (an FMU's call may hang); nothing written" in lines[0]
    ), err
    assert (out / "results.csv").read_text() == "earlier\n"
    assert list(temporary.iterdir()) == []
