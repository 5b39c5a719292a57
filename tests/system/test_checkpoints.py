"""Checkpoints of the whole co-simulation (cosim/snapshot.py, results/checkpoints.py): a run
resumed from any of its checkpoints writes the results.csv of the run that never stopped, byte for
byte (FMI 2.0 and 3.0, both executors, with events, a delay, jitter, and the Jacobi algorithm);
a kill -9 leaves the last whole checkpoint usable; a checkpoint of another scenario, other
settings, other FMUs, another version, or a damaged one is one line, exit 2, nothing written."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from wip_fmu.cli import main
from wip_fmu.cosim.snapshot import Checkpoints, SnapshotError
from wip_fmu.scenario import bind, load

ROOT = Path(__file__).parents[2]
PAPER = ROOT / "scenarios" / "paper.toml"
SHORT = ["--stop", "0.6", "--step", "1e-3", "-q"]
#: a motor cut-out (an override on plant.u) and a tilt set point change, both inside the run
EVENTS = """
[[event]]
time = 0.25
set = "plant.u"
value = 0.0
duration = 0.1

[[event]]
time = 0.45
set = "controller.theta_b_desired"
value = 0.01
"""


def run(*args: object) -> int:
    return main(["run", *map(str, args)])


#: a run's exit: 0, or 1 for the paper's expectations, which judge 10 s, not a shortened run
RAN = (0, 1)


def checkpoints(folder: Path) -> list[Path]:
    return sorted((folder / "checkpoints").glob("*.wipckpt"))


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("executor", ["compiled", "python"])
def test_a_resumed_run_writes_the_results_of_the_run_that_never_stopped(fmus, fmus3, tmp_path, fmi, executor):
    folder = (fmus if fmi == 2 else fmus3)["WipPlant"].parent
    common = [*SHORT, "--fmus", folder, "--fmi", fmi, "--executor", executor]
    assert run(PAPER, "-o", tmp_path / "full", "--checkpoint-every", 0.2, *common) in RAN
    written = checkpoints(tmp_path / "full")
    assert [p.name for p in written] == [f"checkpoint-{k:010d}.wipckpt" for k in (200, 400)]
    expected = (tmp_path / "full" / "results.csv").read_bytes()
    for checkpoint in written:
        assert run(PAPER, "-o", tmp_path / checkpoint.stem, "--resume", checkpoint, *common) in RAN
        assert (tmp_path / checkpoint.stem / "results.csv").read_bytes() == expected


@pytest.mark.parametrize(
    "extra, algorithm",
    [
        (EVENTS, "gauss-seidel"),
        (EVENTS, "jacobi"),
        ("[timing]\ndelay = 2.5e-3\njitter = 4e-4\nseed = 11\n", "gauss-seidel"),
    ],
)
def test_a_snapshot_in_memory_resumes_with_events_timing_and_both_algorithms(fmus, tmp_path, extra, algorithm):
    scenario = tmp_path / "s.toml"
    scenario.write_text(PAPER.read_text().replace('algorithm = "gauss-seidel"', f'algorithm = "{algorithm}"') + extra)
    loaded = load(scenario).with_settings(stop=0.6, step=1e-3)
    with bind(loaded, fmus["WipPlant"].parent) as setup:
        taken = []
        full = setup.run(checkpoints=Checkpoints(150, taken.append))
        assert full.complete and [s.point for s in taken] == [150, 300, 450]
        if extra is EVENTS:  # the second inside the cut-out: its override held, one event applied
            assert taken[1].overrides and taken[1].events_applied == 1
        for snapshot in taken:
            again = setup.run(resume=snapshot)
            assert again.complete and np.array_equal(again.data, full.data), snapshot.point


def test_a_snapshot_of_another_point_or_system_is_refused(fmus):
    loaded = load(PAPER).with_settings(stop=0.3, step=1e-3)
    with bind(loaded, fmus["WipPlant"].parent) as setup:
        taken = []
        setup.run(checkpoints=Checkpoints(100, taken.append))
    with bind(loaded.with_settings(stop=0.3, step=2e-3), fmus["WipPlant"].parent) as other:
        with pytest.raises(SnapshotError, match="is none of this run's"):
            other.run(resume=taken[1])  # t = 0.2 s is step 100 here, not 200


def _rewritten(source: Path, target: Path, change) -> Path:
    with zipfile.ZipFile(source) as old, zipfile.ZipFile(target, "w") as new:
        for info in old.infolist():
            new.writestr(info.filename, change(info.filename, old.read(info.filename)))
    return target


def _other_version(name: str, data: bytes) -> bytes:
    if name != "checkpoint.json":
        return data
    content = json.loads(data)
    return json.dumps({**content, "wip-fmu": "0.0.1"}).encode()


def _other_state(name: str, data: bytes) -> bytes:
    return data[:-1] + bytes([data[-1] ^ 1]) if name == "states/plant" else data


@pytest.fixture(scope="module")
def one_checkpoint(fmus, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("checkpointed")
    assert run(PAPER, "-o", out / "full", "--checkpoint-every", 0.3, *SHORT, "--fmus", fmus["WipPlant"].parent) in RAN
    return checkpoints(out / "full")[0]


@pytest.mark.parametrize(
    "case, message",
    [
        ("stop", "of other settings: simulation.stop was 0.6, this run's is 0.7"),
        ("scenario", "of another scenario (its file's sha256 differs)"),
        ("fmi3", "of other FMUs: plant had the GUID"),
        ("version", "written by wip-fmu 0.0.1"),
        ("state", "damaged: states/plant is not what was written"),
        ("truncated", "damaged or no checkpoint"),
        ("missing", "no such checkpoint file"),
        ("every", "--checkpoint-every: must be at least the step (0.001 s), got 0.0001"),
    ],
)
def test_a_checkpoint_of_another_run_or_a_damaged_one_is_one_line_and_exit_2(
    fmus, fmus3, tmp_path, capsys, one_checkpoint, case, message
):
    folder, scenario, checkpoint = fmus["WipPlant"].parent, PAPER, one_checkpoint
    args = [*SHORT]
    if case == "stop":
        args[1] = "0.7"
    elif case == "scenario":
        scenario = tmp_path / "paper.toml"
        scenario.write_text(PAPER.read_text() + "\n# another file\n")
    elif case == "fmi3":
        folder, args = fmus3["WipPlant"].parent, [*args, "--fmi", "3"]
    elif case == "version":
        checkpoint = _rewritten(one_checkpoint, tmp_path / "v.wipckpt", _other_version)
    elif case == "state":
        checkpoint = _rewritten(one_checkpoint, tmp_path / "s.wipckpt", _other_state)
    elif case == "truncated":
        checkpoint = tmp_path / "t.wipckpt"
        checkpoint.write_bytes(one_checkpoint.read_bytes()[:-100])
    elif case == "missing":
        checkpoint = tmp_path / "nothing.wipckpt"
    elif case == "every":
        args = [*args, "--checkpoint-every", "1e-4"]
    capsys.readouterr()
    code = run(scenario, "-o", tmp_path / "out", "--resume", checkpoint, *args, "--fmus", folder)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and message in err[0], err
    assert not (tmp_path / "out").exists()


@pytest.mark.killed_workers
def test_a_kill_leaves_the_last_whole_checkpoint_usable(fmus, tmp_path):
    """kill -9 at a random moment of a run paced to last 2 s (--realtime --speed 2) that writes a
    checkpoint every 50 steps: every file under a checkpoint's name is whole, and the last one
    resumes to the run that never stopped."""
    args = ["--stop", "4", "--step", "1e-3", "-q", "--fmus", str(fmus["WipPlant"].parent)]
    assert run(PAPER, "-o", tmp_path / "full", *args) in RAN
    killed = tmp_path / "killed"
    command = [sys.executable, "-m", "wip_fmu.cli", "run", str(PAPER), "-o", str(killed), *args]
    process = subprocess.Popen([*command, "--checkpoint-every", "0.05", "--realtime", "--speed", "2"])
    deadline = time.monotonic() + 60
    while not checkpoints(killed) and time.monotonic() < deadline:
        time.sleep(0.005)
    time.sleep(0.2 + 1.2 * np.random.default_rng().random())
    process.send_signal(signal.SIGKILL)
    process.wait()
    written = checkpoints(killed)
    assert written and not (killed / "results.csv").exists(), "the run ended before the kill"
    for checkpoint in written:
        with zipfile.ZipFile(checkpoint) as archive:
            assert archive.testzip() is None, checkpoint
    assert run(PAPER, "-o", tmp_path / "resumed", "--resume", written[-1], *args) in RAN
    assert (tmp_path / "resumed" / "results.csv").read_bytes() == (tmp_path / "full" / "results.csv").read_bytes()
    # a run into the killed one's folder removes what it was writing when it was killed
    (killed / "checkpoints" / ".checkpoint-0000000050.wipckpt.left").mkdir(exist_ok=True)
    assert run(PAPER, "-o", killed, "--checkpoint-every", "1", *args) in RAN
    assert not list((killed / "checkpoints").glob(".*"))


def _forged(source: Path, target: Path, how: str) -> Path:
    """``source`` changed as a forger would, its digests made to match: the states of plant and
    observer exchanged, its point moved, plant's state under another component's name, or rows
    far more than its point has."""
    import hashlib
    import io

    with zipfile.ZipFile(source) as old:
        members = {name: old.read(name) for name in old.namelist()}
    content = json.loads(members.pop("checkpoint.json"))
    if how == "exchanged":
        members["states/plant"], members["states/observer"] = members["states/observer"], members["states/plant"]
    elif how == "point":
        content["point"] -= 100
    elif how == "unknown":
        members["states/rider"] = members.pop("states/plant")
    elif how == "rows":
        big = io.BytesIO()
        np.save(big, np.zeros((20_000, 128)), allow_pickle=False)  # 20 MB of rows for 300 points
        members["rows.npy"] = big.getvalue()
    content["sha256"] = {name: hashlib.sha256(data).hexdigest() for name, data in members.items()}
    with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as new:
        new.writestr("checkpoint.json", json.dumps(content))
        for name, data in members.items():
            new.writestr(name, data)
    return target


@pytest.mark.parametrize(
    "how, message",
    [
        ("exchanged", "the state it holds for plant is not one plant's FMU takes"),
        ("point", "its point 200 is not its time 0.3 s at steps of 0.001 s"),
        ("unknown", "holds a state of component 'rider', which this system does not have"),
        ("rows", "rows.npy unpacks to more than"),
    ],
)
def test_a_forged_checkpoint_is_refused_and_the_complete_pair_stays(
    fmus, tmp_path, capsys, one_checkpoint, how, message
):
    """A checkpoint whose digests match what it holds but whose states, point, components or rows
    are not the run's: one line, exit 2, before any state is set; the complete pair already in the
    results folder is left as it was."""
    folder = fmus["WipPlant"].parent
    out = tmp_path / "out"
    assert run(PAPER, "-o", out, *SHORT, "--fmus", folder) in RAN
    before = {name: (out / name).read_bytes() for name in ("results.csv", "summary.json")}
    forged = _forged(one_checkpoint, tmp_path / "forged.wipckpt", how)
    capsys.readouterr()
    code = run(PAPER, "-o", out, "--resume", forged, *SHORT, "--fmus", folder)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and message in err[0], err
    assert {name: (out / name).read_bytes() for name in before} == before


def test_a_run_that_fails_from_a_resumed_state_keeps_the_complete_pair(
    fmus, tmp_path, capsys, one_checkpoint, monkeypatch
):
    """A resumed run that ends in an error (here the run's result made one) says so in one line,
    exit 1, and does not write its pair over the complete one in the folder."""
    from dataclasses import replace

    from wip_fmu import runs

    folder = fmus["WipPlant"].parent
    out = tmp_path / "out"
    assert run(PAPER, "-o", out, *SHORT, "--fmus", folder) in RAN
    before = {name: (out / name).read_bytes() for name in ("results.csv", "summary.json")}
    real = runs.execute

    def failing(*args, **kwargs):
        done = real(*args, **kwargs)
        return replace(done, result=replace(done.result, status="error", message="observer: fmi2DoStep returned Error"))

    monkeypatch.setattr(runs, "execute", failing)
    capsys.readouterr()
    code = run(PAPER, "-o", out, "--resume", one_checkpoint, *SHORT, "--fmus", folder)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1 and "the complete results in" in err[0] and "are kept" in err[0], err
    assert {name: (out / name).read_bytes() for name in before} == before
