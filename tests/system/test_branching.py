"""Sweeps that branch (study/branching.py): the common start runs once, to T, and every run goes on
from its checkpoint; the rows equal those of the same sweep run in full, and a run or a key that
would act before T is refused, not branched wrongly."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from wip_fmu.cli import main

ROOT = Path(__file__).parents[2]
#: a rider's push (a pulse on the plant's external torque) that begins at 1 s, on the paper's loop
BASE = (
    (ROOT / "scenarios" / "paper.toml").read_text()
    + """
[[disturbance]]
kind = "pulse"
start = 1.0
duration = 0.1
value = 50.0

[[event]]
time = 1.2
set = "controller.u_max"
value = 400.0
"""
)
SWEEP = """
scenario = "base.toml"
{branch}

[[parameter]]
key = "disturbance[2].value"
values = [-200.0, 80.0, 300.0]

[[parameter]]
key = "{second}"
values = {values}
"""


def sweep(tmp_path: Path, fmus, name: str, branch: str, second: str = "event[1].value", values: str = "[150.0, 1e9]"):
    (tmp_path / "base.toml").write_text(
        BASE.replace("stop = 10.0", "stop = 1.6").replace("step = 1e-4 ", "step = 1e-3 ")
    )
    path = tmp_path / f"{name}.toml"
    path.write_text(SWEEP.format(branch=branch, second=second, values=values))
    out = tmp_path / name
    code = main(["sweep", str(path), "-o", str(out), "--fmus", str(fmus["WipPlant"].parent), "--workers", "2", "-q"])
    if not (out / "runs.csv").exists():
        return code, []
    with open(out / "runs.csv", newline="") as file:
        return code, sorted(csv.DictReader(file), key=lambda r: int(r["run"]))


def test_branched_runs_give_the_rows_of_full_runs(fmus, tmp_path):
    _, full = sweep(tmp_path, fmus, "full", "")
    _, branched = sweep(tmp_path, fmus, "branched", "branch_at = 0.9")
    assert len(full) == len(branched) == 6 and (tmp_path / "branched" / "branch.wipckpt").is_file()
    statuses = {row["status"] for row in full}
    assert statuses <= {"completed", "discarded"} and len({row["max_abs_u"] for row in full}) > 1, statuses
    for a, b in zip(full, branched):
        assert {k: v for k, v in a.items() if k != "wall_time"} == {k: v for k, v in b.items() if k != "wall_time"}


def test_a_run_whose_disturbance_acts_before_the_branch_is_invalid(fmus, tmp_path):
    _, rows = sweep(tmp_path, fmus, "early", "branch_at = 0.9", "disturbance[2].start", "[1.0, 0.5]")
    early = [row for row in rows if float(row["disturbance[2].start"]) == 0.5]
    later = [row for row in rows if float(row["disturbance[2].start"]) == 1.0]
    assert early and all(
        row["status"] == "invalid" and "sources differ from the common start" in row["message"] for row in early
    )
    assert later and all(row["status"] in ("completed", "discarded") for row in later)


@pytest.mark.parametrize(
    "branch, second, message",
    [
        ("branch_at = 0.9", "plant.m_b", "parameter[2] plant.m_b acts from the start"),
        ("branch_at = 0.9005", "event[1].value", "branch_at: 0.9005 s is no communication point"),
        ("branch_at = 2.0", "event[1].value", "branch_at: 2 s is no communication point inside the run"),
        ("branch_at = -1", "event[1].value", "branch_at: must be > 0"),
    ],
)
def test_a_branch_that_cannot_hold_is_one_line_and_exit_2(fmus, tmp_path, capsys, branch, second, message):
    code, rows = sweep(tmp_path, fmus, "bad", branch, second, "[70.0, 80.0]")
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and message in err[0], err
    assert not rows and not (tmp_path / "bad").exists()
