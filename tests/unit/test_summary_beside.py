"""The summary.json beside a results table, as plot and animate read it: what `wip-fmu run` writes
gives the figures their title and the animation its geometry; anything else is one line naming the
file and the key, exit 2, nothing drawn. And the animation's speed, before any frame is made."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

from wip_fmu.cli import main
from wip_fmu.cosim.row_store import Table
from wip_fmu.results import store

DRAWN = '"drawn": {"body": "plant", "boundary_layer": 0.01}'
GOOD = {
    "scenario": {"name": "mine"},
    "metrics": {"fell": False},
    "fmus": {"plant": {"parameters": {"r": 0.3}}},
    "drawn": {"body": "plant", "boundary_layer": 0.01},
}
#: (summary.json's text, the key the line names)
BAD = [
    ("[1, 2]", "(the file)"),
    ('"text"', "(the file)"),
    ('{"scenario": "x"}', "scenario"),
    ('{"scenario": ["x"]}', "scenario"),
    ('{"metrics": 3}', "metrics"),
    ('{"fmus": []}', "fmus"),
    ('{"fmus": {"plant": 1}, ' + DRAWN + "}", "fmus.plant"),
    ('{"fmus": {"plant": {"parameters": "r=1"}}, ' + DRAWN + "}", "fmus.plant.parameters"),
    ('{"drawn": 3}', "drawn"),
    ('{"drawn": {"body": 3}}', "drawn.body"),
    ("{not json", "not a summary"),
    ("", "not a summary"),
]


def table(stop: float = 1.0) -> Table:
    t = np.linspace(0.0, stop, 51)
    columns = {"time": t, "plant.theta_w": t, "plant.theta_b": 0.1 * np.sin(t)}
    return Table(list(columns), [np.column_stack(list(columns.values()))])


def results(folder, summary: str | None, stop: float = 1.0):
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / "results.csv", "wb") as file:
        store.write_csv(file, table(stop))
    if summary is not None:
        (folder / "summary.json").write_text(summary)
    return folder / "results.csv"


def test_a_summary_of_a_run_gives_its_facts(tmp_path):
    beside = store.summary_beside(results(tmp_path, json.dumps(GOOD)))
    assert beside == store.Beside("mine", False, {"r": 0.3}, phi=0.01)
    assert store.summary_beside(results(tmp_path / "alone", None)) == store.Beside()


@pytest.mark.parametrize("command", ["plot", "animate"])
@pytest.mark.parametrize("text, key", BAD, ids=[f"{i}:{k}" for i, (_, k) in enumerate(BAD)])
def test_a_summary_that_is_not_one_is_one_line(tmp_path, capsys, command, text, key):
    csv = results(tmp_path / "run", text)
    assert main([command, str(csv), "-o", str(tmp_path / ("figures" if command == "plot" else "a.gif"))]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "summary.json" in err and key in err
    assert not (tmp_path / "figures").exists() and not (tmp_path / "a.gif").exists()


def test_a_summary_that_is_a_fifo_is_refused_at_once(tmp_path, capsys):
    csv = results(tmp_path / "run", None)
    os.mkfifo(tmp_path / "run" / "summary.json")
    assert main(["plot", str(csv), "-o", str(tmp_path / "figures")]) == 2
    assert "a FIFO" in capsys.readouterr().err


@pytest.mark.parametrize("speed", [1e-12, 1e-300, 5e-324])
def test_a_speed_that_makes_too_many_frames_is_refused_before_any_is_made(tmp_path, capsys, speed):
    csv = results(tmp_path / "run", None)
    assert main(["animate", str(csv), "-o", str(tmp_path / "a.gif"), "--speed", repr(speed)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "more than" in err and not (tmp_path / "a.gif").exists()


@pytest.mark.parametrize("speed", ["0", "-1", "nan", "inf"])
def test_a_speed_that_is_no_speed_is_refused(tmp_path, capsys, speed):
    csv = results(tmp_path / "run", None)
    assert main(["animate", str(csv), "-o", str(tmp_path / "a.gif"), "--speed", speed]) == 2
    assert "--speed" in capsys.readouterr().err


def test_a_huge_speed_gives_the_first_and_the_last_frame(tmp_path):
    from wip_fmu.results.animation import frame_count, frame_times

    assert frame_count(0.0, 1.0, 1e308) == 1 and len(frame_times(0.0, 1.0, 1e308)) == 2
    assert frame_count(0.0, math.inf) == math.inf


def test_a_summary_gives_the_figures_their_marks(tmp_path):
    """The controller's phi, the run's events (a duration's release too) and the stop time."""
    summary = {
        **GOOD,
        "stop_time": 0.87,
        "fmus": {**GOOD["fmus"], "controller": {"parameters": {"phi": 0.01}}},
        # as `wip-fmu run` writes them (a cut-out of 0.1 s: the override, then its release), and one
        # that is not an event
        "events": [[0.5, "plant.u", 0.0], [0.6, "plant.u", None], ["x", 1]],
    }
    beside = store.summary_beside(results(tmp_path, json.dumps(summary)))
    assert beside.phi == 0.01 and beside.stop_time == 0.87
    assert beside.events == ((0.5, "plant.u = 0.0"), (0.6, "plant.u released"))
