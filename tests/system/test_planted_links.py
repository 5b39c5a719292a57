"""Every output wip-fmu writes goes through a temporary file in a private folder (files.writing /
private_folder), and every lock file is opened without following a link (files.open_lock): a
symbolic link planted at any name a writer used to use, or at a lock's name, is never followed."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from wip_fmu.cli import main
from wip_fmu.cosim.row_store import Table
from wip_fmu.results import store
from wip_fmu.study import sweep

ROOT = Path(__file__).parents[2]


def victim(tmp_path: Path) -> Path:
    path = tmp_path / "victim"
    path.write_text("untouched")
    return path


def plant_links(folder: Path, names: list[str], target: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for name in names:
        (folder / name).symlink_to(target)


def small_table() -> Table:
    t = np.linspace(0.0, 1.0, 11)
    return Table(["time", "plant.theta_b"], [np.column_stack([t, np.sin(t)])])


#: (writer, the names it used to write through, in its folder): each run in this process
PREDICTABLE = {
    "results pair": [
        f".results.csv.{os.getpid()}.tmp",
        f".summary.json.{os.getpid()}.tmp",
        f".results.csv.{os.getpid()}.previous",
    ],
    "sweep record": [f".sweep.json.{os.getpid()}.tmp", f".runs.csv.{os.getpid()}.tmp"],
}


def test_the_results_pair_follows_no_planted_temporary(tmp_path):
    target = victim(tmp_path)
    folder = tmp_path / "out"
    plant_links(folder, PREDICTABLE["results pair"], target)
    store.write(folder, small_table(), {"status": "completed"})
    store.write(folder, small_table(), {"status": "completed"})  # and over an earlier pair
    assert target.read_text() == "untouched"
    assert store.read(folder / "results.csv")["plant.theta_b"][-1] == pytest.approx(np.sin(1.0))


@pytest.mark.parametrize("lock", ["results", "sweep", "runs.csv"])  # runs.csv: the one file written in place
def test_a_link_at_a_lock_is_refused_in_one_line(tmp_path, lock, capsys, fmus):
    target = victim(tmp_path)
    folder = tmp_path / "out"
    name = {"results": store.LOCK, "sweep": sweep.LOCK, "runs.csv": sweep.RUNS}[lock]
    plant_links(folder, [name], target)
    if lock == "results":
        with pytest.raises(Exception) as error:
            store.write(folder, small_table(), {"status": "completed"})
        message = str(error.value)
    else:
        path = tmp_path / "s.toml"
        path.write_text(
            f'scenario = "{ROOT / "scenarios" / "paper.toml"}"\nmode = "grid"\n'
            '[[parameter]]\nkey = "simulation.stop"\nvalues = [0.01]\n'
        )
        fmu_dir = str(next(iter(fmus.values())).parent)
        assert main(["sweep", str(path), "-o", str(folder), "-q", "--workers", "1", "--fmus", fmu_dir]) == 2
        message = capsys.readouterr().err
        assert message.count("\n") == 1
    assert "symbolic link" in message and target.read_text() == "untouched"
    assert os.readlink(folder / name) == str(target)  # left as it was, for its owner to see


def test_a_resumed_sweep_follows_no_planted_temporary(tmp_path, fmus):
    """A sweep that rewrites its runs.csv (dropping lost rows) and its record does it privately."""
    target = victim(tmp_path)
    folder = tmp_path / "out"
    path = tmp_path / "s.toml"
    path.write_text(
        f'scenario = "{ROOT / "scenarios" / "paper.toml"}"\nmode = "grid"\n'
        '[[parameter]]\nkey = "simulation.stop"\nvalues = [0.01, 0.02]\n'
    )
    fmu_dir = str(next(iter(fmus.values())).parent)
    plant_links(folder, PREDICTABLE["sweep record"], target)
    assert main(["sweep", str(path), "-o", str(folder), "-q", "--workers", "1", "--fmus", fmu_dir]) == 0
    runs = folder / sweep.RUNS
    rows = runs.read_text().splitlines()
    runs.write_text("\n".join([rows[0], rows[1], rows[2].replace("completed", "lost")]) + "\n")
    assert main(["sweep", str(path), "-o", str(folder), "-q", "--workers", "1", "--fmus", fmu_dir]) == 0
    assert target.read_text() == "untouched" and len(runs.read_text().splitlines()) == 3
