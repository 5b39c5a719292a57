"""The master on FMI 3.0 slaves (issue: FMI 3.0): the paper's loop of FMI 3.0 FMUs, through
fmpy's fmi3 functions on the same per-step path as FMI 2.0, gives the FMI 2.0 loop's numbers;
FMUs of both versions connect (an FMI 2.0 Real to an FMI 3.0 Float64); and the command line:
``build --fmi 3``, ``run --fmi 3`` and ``[system] fmi``, the exports' refusal, sweeps."""

import csv
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from wip_fmu.build import is_current
from wip_fmu.cli import main
from wip_fmu.cosim.master import simulate
from wip_fmu.cosim.slave import Slave3, open_slave
from wip_fmu.locations import fmu_folder
from wip_fmu.registry import FMUS
from wip_fmu.results.store import read
from wip_fmu.scenario import bind, load
from wip_fmu.study import sweep_file

PAPER = Path(__file__).parents[2] / "scenarios" / "paper.toml"
SWEEPS = Path(__file__).parents[2] / "sweeps"


@pytest.fixture(scope="module")
def fmi3(fmus3):
    return fmus3["WipPlant"].parent


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return next(iter(fmus.values())).parent


def run(folder, algorithm="gauss-seidel", fmi=2, fmus=None, **settings):
    """paper.toml on the built FMUs of ``folder`` (FMI version ``fmi``), some components' from ``fmus``."""
    scenario = replace(load(PAPER).with_settings(**settings), fmi=fmi, fmus=fmus or {})
    setup = bind(scenario, folder)
    return simulate(setup.system, replace(setup.settings, algorithm=algorithm), setup.sources, setup.events)


@pytest.mark.slow
@pytest.mark.parametrize(("step", "stop"), [(1e-3, 2.0), (1e-4, 10.0)])
def test_the_fmi3_loop_gives_the_fmi2_loops_theta_b(fmi3, fmu_dir, step, stop):
    three, two = run(fmi3, fmi=3, step=step, stop=stop), run(fmu_dir, step=step, stop=stop)
    assert three.complete and two.complete and three.columns == two.columns
    assert np.max(np.abs(three["plant.theta_b"] - two["plant.theta_b"])) <= 1e-9
    assert abs(three["plant.theta_b"][0]) > 0.17 and abs(three["plant.theta_b"][-1]) < 1e-3  # it settled


def test_fmus_of_both_versions_make_one_loop(fmi3, fmu_dir, tmp_path):
    """An FMI 2.0 plant with an FMI 3.0 observer and controller: Real and Float64 ports connected
    both ways, Gauss-Seidel and Jacobi, the same numbers as the all-FMI 2.0 loop."""
    newer = {"observer": fmi3 / "WipObserver.fmu", "controller": fmi3 / "WipController.fmu"}
    for algorithm in ("gauss-seidel", "jacobi"):
        both = run(fmu_dir, fmus=newer, step=1e-3, stop=1.0, algorithm=algorithm)
        two = run(fmu_dir, step=1e-3, stop=1.0, algorithm=algorithm)
        assert both.complete and np.max(np.abs(both["plant.theta_b"] - two["plant.theta_b"])) <= 1e-9
        np.testing.assert_allclose(both["controller.u"], two["controller.u"], rtol=0, atol=1e-9)


def test_an_fmi3_slave_sets_and_gets_by_name_through_fmi3_calls(fmi3):
    with open_slave(fmi3 / "WipPlant.fmu", "plant") as slave:
        assert isinstance(slave, Slave3)
        slave.set({"theta_b_0": 0.2, "u": 3.0})
        slave.setup(0.0, 1.0)
        slave.enter_initialization()
        slave.exit_initialization()
        assert slave.get(["theta_b", "u", "time"]) == [0.2, 3.0, 0.0]
        assert slave.step(0.0, 1e-3) and slave.get(["time"]) == [1e-3]
        assert slave.get_one("theta_b") != 0.2  # it moved


# --- on the command line ------------------------------------------------------------------------


@pytest.mark.slow
def test_build_fmi3_writes_the_four_fmi3_fmus(tmp_path, capsys):
    assert main(["build", "--fmi", "3", "-o", str(tmp_path)]) == 0
    written = [Path(line) for line in capsys.readouterr().out.split()]
    assert sorted(p.name for p in written) == sorted(spec.file for spec in FMUS)
    for path in written:
        assert read_model_description(str(path)).fmiVersion == "3.0" and validate_fmu(str(path)) == []
    assert is_current(tmp_path, fmi=3) and not is_current(tmp_path, fmi=2)


def test_the_default_folders_of_the_two_versions():
    assert fmu_folder(3) == fmu_folder(2) / "fmi3" and fmu_folder() == fmu_folder(2)


def _cli_run(folder, out, *extra):
    args = ["run", str(PAPER), "--step", "1e-3", "--stop", "2", "--fmus", str(folder), "-o", str(out), "-q", *extra]
    return main(args)


def test_run_fmi3_on_the_command_line_gives_the_fmi2_runs_table(fmi3, fmu_dir, tmp_path):
    assert _cli_run(fmi3, tmp_path / "three", "--fmi", "3") == _cli_run(fmu_dir, tmp_path / "two")
    three, two = read(tmp_path / "three" / "results.csv"), read(tmp_path / "two" / "results.csv")
    assert list(three) == list(two) and len(three["time"]) == 2001
    assert np.max(np.abs(three["plant.theta_b"] - two["plant.theta_b"])) <= 1e-9
    summary = json.loads((tmp_path / "three" / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["versions"]["pythonfmu3"] == "0.3.4"
    assert {fmu["fmi"] for fmu in summary["fmus"].values()} == {"3.0"}
    before = json.loads((tmp_path / "two" / "summary.json").read_text())
    assert {fmu["fmi"] for fmu in before["fmus"].values()} == {"2.0"}


def test_the_scenario_key_chooses_the_version_and_the_option_overrides_it(fmi3, fmu_dir, tmp_path, capsys):
    scenario = tmp_path / "paper3.toml"
    scenario.write_text(PAPER.read_text() + "\n[system]\nfmi = 3\n")
    assert "[system]\nfmi = 3" in scenario.read_text()
    args = ["run", str(scenario), "--step", "1e-3", "--stop", "0.5", "-q"]
    on_three = main([*args, "--fmus", str(fmi3), "-o", str(tmp_path / "a")])
    assert (tmp_path / "a" / "results.csv").is_file()
    # FMI 2.0 FMUs where the scenario asks for FMI 3.0: one line naming the key and the fix, nothing run
    assert main([*args, "--fmus", str(fmu_dir), "-o", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is an FMI 2.0 FMU, and the run is on FMI 3.0 FMUs ([system] fmi or --fmi)" in err
    assert "wip-fmu build --fmi 3" in err and not (tmp_path / "b").exists()
    # --fmi 2 overrides the key
    assert main([*args, "--fmus", str(fmu_dir), "-o", str(tmp_path / "c"), "--fmi", "2"]) == on_three
    np.testing.assert_array_equal(
        read(tmp_path / "a" / "results.csv")["plant.theta_b"], read(tmp_path / "c" / "results.csv")["plant.theta_b"]
    )


@pytest.mark.parametrize(
    ("value", "reason"),
    [("4", "system.fmi: must be the FMI version of the built FMUs, 2 or 3, got 4"), ('"3"', "got a string '3'")],
)
def test_a_wrong_version_key_is_one_line(tmp_path, capsys, value, reason):
    scenario = tmp_path / "bad.toml"
    scenario.write_text(f"[system]\nfmi = {value}\n")
    assert main(["run", str(scenario), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and reason in err and not (tmp_path / "out").exists()


def test_a_wrong_version_option_is_refused(capsys):
    with pytest.raises(SystemExit) as done:
        main(["build", "--fmi", "4"])
    assert done.value.code == 2 and "invalid choice: 4 (choose from 2, 3)" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["export-ssp", "export-container"])
def test_the_exports_refuse_fmi3_before_building_anything(command, tmp_path, capsys, monkeypatch):
    from wip_fmu.cli import commands as cli

    monkeypatch.setattr(cli, "_fmu_dir", lambda *_: pytest.fail("no FMUs are built or read for a refused export"))
    target = tmp_path / ("paper.ssp" if command == "export-ssp" else "paper.fmu")
    assert main([command, str(PAPER), "--fmi", "3", "-o", str(target)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "the run is on FMI 3.0 FMUs" in err and "hold FMI 2.0 FMUs only" in err
    assert not target.exists()


@pytest.mark.slow
def test_a_sweep_runs_on_the_version_of_its_base_scenario(fmi3, fmu_dir, tmp_path):
    """Its rows are the FMI 3.0 loop's: the same as the FMI 2.0 sweep's, run for run."""
    base = tmp_path / "base.toml"
    base.write_text(PAPER.read_text() + "\n[system]\nfmi = 3\n")
    file = tmp_path / "sweep.toml"
    file.write_text(
        'scenario = "base.toml"\n\n[[parameter]]\nkey = "simulation.step"\nvalues = [1e-3, 2e-3]\n'
        '[[parameter]]\nkey = "simulation.stop"\nvalues = [0.5]\n'
    )
    assert sweep_file.load(file).fmi == 3 and sweep_file.load(SWEEPS / "sampling_rate.toml").fmi == 2
    assert main(["sweep", str(file), "-o", str(tmp_path / "three"), "--fmus", str(fmi3), "--workers", "1", "-q"]) == 0
    base.write_text(PAPER.read_text())
    assert main(["sweep", str(file), "-o", str(tmp_path / "two"), "--fmus", str(fmu_dir), "--workers", "1", "-q"]) == 0
    three, two = (list(csv.DictReader(open(tmp_path / name / "runs.csv"))) for name in ("three", "two"))
    assert len(three) == 2 and [r["status"] for r in three] == ["completed"] * 2
    varying = {"wall_time"}  # the only column of a row that is not a result of the run
    assert [{k: v for k, v in r.items() if k not in varying} for r in three] == [
        {k: v for k, v in r.items() if k not in varying} for r in two
    ]


@pytest.mark.parametrize("name", sorted(p.stem for p in PAPER.parent.glob("*.toml")))
def test_every_shipped_scenario_gives_the_same_run_on_both_versions(name, fmi3, fmu_dir):
    """Events (tunable parameters, input overrides), falls, tables and mismatches: every column of
    the FMI 3.0 run equals the FMI 2.0 run's, over 1.5 s at 1 ms, and both end alike."""
    scenario = load(PAPER.parent / f"{name}.toml").with_settings(step=1e-3, stop=1.5)
    runs = []
    for folder, fmi in ((fmu_dir, 2), (fmi3, 3)):
        setup = bind(replace(scenario, fmi=fmi), folder)
        runs.append(simulate(setup.system, setup.settings, setup.sources, setup.events))
    two, three = runs
    assert (three.status, three.stop_time, three.columns) == (two.status, two.stop_time, two.columns)
    for column in two.columns:
        np.testing.assert_array_equal(three[column], two[column], err_msg=column)
