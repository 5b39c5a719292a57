"""Each component at its own rate on the FMUs: paper.toml with the controller and the observer at
1 ms and the plant at 0.1 ms against the continuous reference, the held columns, both executors
and both FMI versions to the bit, a rate of the base step as no rate at all, and the refusals."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from wip_fmu.cli import main
from wip_fmu.results import analysis
from wip_fmu.scenario import bind, load

PAPER = Path(__file__).parents[2] / "scenarios" / "paper.toml"
RATES = "[system.rates]\ncontroller = 1e-3\nobserver = 1e-3\n\n"


def scenario(tmp_path: Path, rates: str = RATES) -> Path:
    path = tmp_path / "paper_rates.toml"
    path.write_text(PAPER.read_text().replace("[plant]", rates + "[plant]", 1))
    return path


def run(path: Path, fmu_dir: Path, **changes):
    loaded = load(path).with_settings(stop=2.0, output_interval=1e-4)
    setup = bind(replace(loaded, settings=replace(loaded.settings, **changes)), fmu_dir)
    return setup, setup.run()


def test_the_paper_with_a_1_ms_controller_stays_up_near_the_reference_and_holds_its_columns(fmus, tmp_path):
    setup, result = run(scenario(tmp_path), fmus["WipPlant"].parent)
    assert result.complete and result.executor == "compiled"
    assert analysis.reference_error(result, setup) < 2e-3
    for column in ("controller.u", "observer.tau_d1_hat"):
        changes = np.flatnonzero(np.diff(result[column]) != 0) + 1
        assert len(changes) > 100 and np.all(changes % 10 == 0), column  # every tenth row of 0.1 ms
    assert np.count_nonzero(np.diff(result["plant.theta_b"]) == 0) == 0  # the plant at every row


def test_both_executors_and_both_fmi_versions_give_the_same_bits(fmus, fmus3, tmp_path):
    path = scenario(tmp_path)
    _, compiled = run(path, fmus["WipPlant"].parent)
    _, python = run(path, fmus["WipPlant"].parent, executor="python")
    loaded = load(path).with_settings(stop=2.0, output_interval=1e-4)
    fmi3 = bind(replace(loaded, fmi=3), fmus3["WipPlant"].parent).run()
    assert np.array_equal(compiled.data, python.data) and np.array_equal(compiled.data, fmi3.data)


def test_every_rate_the_base_step_is_the_run_without_rates(fmus, tmp_path):
    fmu_dir = fmus["WipPlant"].parent
    _, plain = run(PAPER, fmu_dir)
    _, same = run(scenario(tmp_path, "[system.rates]\ncontroller = 1e-4\nobserver = 0.0001\n\n"), fmu_dir)
    assert np.array_equal(plain.data, same.data)


@pytest.mark.parametrize(
    "rates, words",
    [
        (
            "controller = 1.5e-4",
            "system.rates.controller: must be a whole multiple of the step (0.0001 s), got 0.00015",
        ),
        ("controller = 0.0", "system.rates.controller: must be > 0, got 0"),
        ("controller = -1e-3", "system.rates.controller: must be > 0, got -0.001"),
        ('controller = "1 ms"', "system.rates.controller"),
        ("controler = 1e-3", "system.rates.controler: no component 'controler' (did you mean 'controller'?)"),
    ],
)
def test_a_rate_that_cannot_be_is_one_line_and_exit_2(fmus, tmp_path, capsys, rates, words):
    path = scenario(tmp_path, f"[system.rates]\n{rates}\n\n")
    assert main(["run", str(path), "-q", "-o", str(tmp_path / "out"), "--fmus", str(fmus["WipPlant"].parent)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err, err
    assert not (tmp_path / "out").exists()


def test_a_step_that_does_not_divide_a_rate_is_refused(fmus, tmp_path, capsys):
    path = scenario(tmp_path)
    code = main(
        ["run", str(path), "-q", "--step", "3e-4", "-o", str(tmp_path / "out"), "--fmus", str(fmus["WipPlant"].parent)]
    )
    err = capsys.readouterr().err
    assert code == 2 and "--step 0.0003: system.rates.controller must be a whole multiple of this step" in err, err


@pytest.mark.parametrize("executor", ["compiled", "python"])
def test_a_checkpoint_between_a_slow_components_steps_resumes_to_the_same_bits(fmus, tmp_path, executor):
    """Checkpoints every 53 base steps of 0.1 ms: most fall inside the controller's 1 ms period
    (after its step, before its exchange); a run resumed from each ends as the run that never stopped."""
    from wip_fmu.cosim.snapshot import Checkpoints

    loaded = load(scenario(tmp_path)).with_settings(stop=0.03, output_interval=1e-4)
    loaded = replace(loaded, settings=replace(loaded.settings, executor=executor))
    with bind(loaded, fmus["WipPlant"].parent) as setup:
        taken = []
        full = setup.run(checkpoints=Checkpoints(53, taken.append))
        assert full.complete and [s.point % 10 for s in taken][:3] == [3, 6, 9]
        for snapshot in taken:
            again = setup.run(resume=snapshot)
            assert again.complete and np.array_equal(again.data, full.data), snapshot.point


def test_events_between_a_slow_components_steps_give_the_same_bits_in_both_executors(fmus, tmp_path):
    """An override of the plant's torque from 12.3 ms for 5 ms and a new set point of the 1 ms
    controller at 15.5 ms, neither on the controller's grid: both executors agree to the bit, and
    the plant holds the override's torque over it."""
    events = (
        '\n[[event]]\ntime = 0.0123\nset = "plant.u"\nvalue = 0.0\nduration = 0.005\n'
        '\n[[event]]\ntime = 0.0155\nset = "controller.theta_b_desired"\nvalue = 0.01\n'
    )
    path = scenario(tmp_path)
    path.write_text(path.read_text() + events)
    _, compiled = run(path, fmus["WipPlant"].parent, stop=0.05)
    _, python = run(path, fmus["WipPlant"].parent, stop=0.05, executor="python")
    assert compiled.complete and np.array_equal(compiled.data, python.data)
    held = compiled["plant.u_applied"][(compiled["time"] > 0.0124) & (compiled["time"] < 0.0172)]
    assert np.all(held == 0.0)


@pytest.mark.parametrize("command", ["export-ssp", "export-container"])
def test_an_export_of_a_system_with_rates_is_refused_in_one_line(fmus, tmp_path, capsys, command):
    target = tmp_path / ("out.ssp" if command == "export-ssp" else "out.fmu")
    code = main([command, str(scenario(tmp_path)), "-o", str(target), "--fmus", str(fmus["WipPlant"].parent)])
    err = capsys.readouterr().err
    assert (
        code == 2
        and err.count("\n") == 1
        and "system.rates.controller: a component's own rate cannot be exported" in err
    )
    assert not target.exists()
