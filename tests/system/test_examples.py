"""The scripts of examples/, each run as a user runs it, against an independent expectation: the
metric a script prints against the one computed from the table it wrote, the loop wired by hand in
plain fmpy against our master's run of the same scenario, a sweep's row against a run alone."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import wip_fmu
from wip_fmu.results.store import read_table

ROOT = Path(__file__).parents[2]
EXAMPLES = ROOT / "examples"


def script(name: str, *args: str, cwd: Path) -> str:
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / name), *args], capture_output=True, text=True, cwd=cwd, timeout=300
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def master_run(fmus: Path, stop: float, step: float | None = None, **keys: float):
    scenario = wip_fmu.load_document(ROOT / "scenarios" / "paper.toml", keys)
    settings = {"stop": stop, **({"step": step} if step else {})}
    with wip_fmu.bind(scenario.with_settings(**settings), fmus) as setup:
        return wip_fmu.execute(setup)


def printed(out: str, name: str) -> float:
    return float(next(line.split("=", 1)[1] for line in out.splitlines() if line.strip().startswith(f"{name} =")))


def test_heavier_rider_prints_the_metrics_of_the_table_it_writes(fmus, tmp_path):
    folder = fmus["WipPlant"].parent
    out = script("heavier_rider.py", "--mass", "90", "--stop", "1", "-o", "run", "--fmus", str(folder), cwd=tmp_path)
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    parameters = {name: fmu["parameters"] for name, fmu in summary["fmus"].items()}
    assert parameters["plant"]["m_b"] == 90.0 and parameters["observer"]["m_b_hat"] == 100.0
    table = read_table(tmp_path / "run" / "results.csv")
    after = table["time"] >= parameters["controller"]["T_f"]
    assert printed(out, "max_abs_theta_b_after_T_f") == pytest.approx(np.abs(table["plant.theta_b"][after]).max())
    assert printed(out, "max_abs_u") == pytest.approx(np.abs(table["controller.u"]).max())
    assert (tmp_path / "run" / "overview.png").is_file() and "completed at t = 1 s" in out


def test_the_loop_wired_by_hand_in_plain_fmpy_is_our_masters_loop(fmus, tmp_path):
    folder = fmus["WipPlant"].parent
    out = script("plain_fmpy_loop.py", "--fmus", str(folder), "--step", "1e-3", "--stop", "1", cwd=tmp_path)
    final = dict(item.split("=") for item in out.splitlines()[-1].removeprefix("final ").split())
    run = master_run(folder, stop=1.0, step=1e-3)
    for name in ("theta_w", "theta_b", "omega_w", "omega_b"):
        assert float(final[name]) == run.result[f"plant.{name}"][-1], name  # the same calls: the same bits
    assert not list(tmp_path.glob("**/modelDescription.xml"))


def test_a_small_sweep_from_python_gives_the_rows_of_runs_alone(fmus, tmp_path):
    folder = fmus["WipPlant"].parent
    out = script("small_sweep.py", "--stop", "0.5", "-o", "sweep", "--fmus", str(folder), cwd=tmp_path)
    rows = {float(line.split()[0]): line.split() for line in out.splitlines()[1:6]}
    assert sorted(rows) == [60.0, 80.0, 100.0, 120.0, 140.0] and {r[1] for r in rows.values()} == {"completed"}
    alone = master_run(folder, stop=0.5, **{"plant.m_b": 140.0})
    assert float(rows[140.0][2]) == pytest.approx(alone.metrics["max_abs_theta_b_after_T_f"], rel=1e-3)
