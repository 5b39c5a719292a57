"""The result pair, results.csv and summary.json, is replaced together or not at all: whatever is
in the way, the folder keeps the earlier complete pair or gets the new one (issue: bad input)."""

from __future__ import annotations

import hashlib
import json
import os
import signal

import numpy as np
import pytest

from wip_fmu.cli import main
from wip_fmu.cosim.row_store import Table
from wip_fmu.results import store

COLUMNS = ["time", "x"]


def write(folder, value: float):
    table = Table(COLUMNS, [np.array([[0.0, value]])])
    return store.write(folder, table, {"status": "completed", "value": value})


def pair_is_consistent(folder) -> bool:
    summary = json.loads((folder / store.SUMMARY).read_text())
    return summary["results"]["sha256"] == hashlib.sha256((folder / store.RESULTS).read_bytes()).hexdigest()


def test_a_failed_second_move_puts_the_first_back(tmp_path, monkeypatch):
    write(tmp_path, 1.0)
    before = {name: (tmp_path / name).read_bytes() for name in (store.RESULTS, store.SUMMARY)}
    real, calls = os.replace, []

    def failing(source, target):
        calls.append(target)
        if str(target).endswith(store.SUMMARY):
            raise PermissionError(13, "Permission denied", str(target))
        return real(source, target)

    monkeypatch.setattr(store.os, "replace", failing)
    with pytest.raises(PermissionError):
        write(tmp_path, 2.0)
    monkeypatch.setattr(store.os, "replace", real)
    assert {name: (tmp_path / name).read_bytes() for name in before} == before and pair_is_consistent(tmp_path)
    left = sorted(p.name for p in tmp_path.iterdir() if p.name != store.LOCK)
    assert left == sorted(before)  # no temporary file left


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_between_the_two_moves_comes_after_both(tmp_path, monkeypatch, signum):
    """Ctrl-C (or SIGTERM, which the command line turns into an exception too) sent to the process
    just after the table has moved in: it is delivered once the summary has moved too, so the
    folder holds the new pair whole, the summary naming the table beside it."""
    write(tmp_path, 1.0)
    real = os.replace

    def then_signalled(source, target):
        real(source, target)
        if str(target).endswith(store.RESULTS):
            os.kill(os.getpid(), signum)

    def stop(number, frame):
        raise KeyboardInterrupt(number)

    previous = signal.signal(signum, stop)
    monkeypatch.setattr(store.os, "replace", then_signalled)
    try:
        with pytest.raises(KeyboardInterrupt):
            write(tmp_path, 2.0)
    finally:
        signal.signal(signum, previous)
    assert json.loads((tmp_path / store.SUMMARY).read_text())["value"] == 2.0 and pair_is_consistent(tmp_path)


def test_without_an_earlier_pair_a_failed_move_leaves_nothing(tmp_path, monkeypatch):
    real = os.replace
    monkeypatch.setattr(
        store.os,
        "replace",
        lambda s, t: (
            (_ for _ in ()).throw(OSError(28, "No space left")) if str(t).endswith(store.SUMMARY) else real(s, t)
        ),
    )
    with pytest.raises(OSError):
        write(tmp_path, 2.0)
    assert [p.name for p in tmp_path.iterdir()] == [store.LOCK]


@pytest.mark.parametrize("obstacle", [store.SUMMARY, store.RESULTS])
def test_a_folder_in_the_way_is_found_before_the_run(tmp_path, fmus, capsys, obstacle):
    out = tmp_path / "out"
    (out / obstacle).mkdir(parents=True)
    scenario = tmp_path / "s.toml"
    scenario.write_text("[simulation]\nstop = 0.01\nstep = 1e-3\n")
    code = main(["run", str(scenario), "-o", str(out), "--fmus", str(next(iter(fmus.values())).parent)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and f"{out / obstacle}: is in the way" in err
    assert sorted(p.name for p in out.iterdir()) == [obstacle]


def test_an_output_folder_under_a_file_is_found_before_the_run(tmp_path, fmus, capsys):
    (tmp_path / "file").write_text("")
    scenario = tmp_path / "s.toml"
    scenario.write_text("[simulation]\nstop = 0.01\nstep = 1e-3\n")
    code = main(
        ["run", str(scenario), "-o", str(tmp_path / "file" / "out"), "--fmus", str(next(iter(fmus.values())).parent)]
    )
    err = capsys.readouterr().err
    assert code == 2 and "is a file" in err and err.count("\n") == 1


def test_a_new_pair_replaces_the_old_one_whole(tmp_path):
    write(tmp_path, 1.0)
    write(tmp_path, 2.0)
    assert pair_is_consistent(tmp_path) and json.loads((tmp_path / store.SUMMARY).read_text())["value"] == 2.0


def test_runs_writing_into_one_folder_at_once_leave_one_whole_pair(tmp_path):
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(4) as pool:
        for round_ in range(25):
            list(pool.map(lambda v: write(tmp_path, float(v)), range(round_ * 4, round_ * 4 + 4)))
            assert pair_is_consistent(tmp_path)
