"""WipPlant alone through fmpy: conservation, equilibrium, step independence, the fall."""

import math
from pathlib import Path

import pytest

from wip_fmu.cosim.slave import FmuError, Slave
from wip_fmu.model.parameters import TRUE_BODY

from .helpers import run

STATE = ["theta_w", "theta_b", "omega_w", "omega_b"]


@pytest.fixture
def plant(fmus):
    with Slave(fmus["WipPlant"], "plant") as slave:
        yield slave


def test_energy_is_conserved_without_friction_and_input(plant):
    plant.initialize(0.0, {"D_b": 0.0, "D_w": 0.0, "theta_b_0": 0.2, "omega_w_0": 1.0, "omega_b_0": -0.3})
    e0 = plant.get_one("energy")
    # independent of the FMU's own energy output: recompute it from the state
    rows = run(plant, 500, 1e-3, STATE)
    for _, theta_b, omega_w, omega_b in rows[::50]:
        c = math.cos(theta_b)
        kinetic = 0.5 * (
            TRUE_BODY.m11 * omega_w**2 + 2 * TRUE_BODY.m12 * c * omega_w * omega_b + TRUE_BODY.m22 * omega_b**2
        )
        assert kinetic + TRUE_BODY.G_b * c == pytest.approx(e0, rel=1e-10)


def test_friction_dissipates(plant):
    plant.initialize(0.0, {"theta_b_0": 0.0, "omega_w_0": 2.0})
    e0 = plant.get_one("energy")
    energies = [row[0] for row in run(plant, 200, 1e-3, ["energy"])]
    assert all(b < a for a, b in zip([e0, *energies], energies))


def test_upright_equilibrium_is_kept(plant):
    plant.initialize(0.0, {"theta_b_0": 0.0, "theta_w_0": 0.5})
    rows = run(plant, 1000, 1e-3, STATE)
    assert rows[-1] == [0.5, 0.0, 0.0, 0.0]


def held_run(fmus, steps, h, max_step):
    with Slave(fmus["WipPlant"], "plant") as slave:
        slave.initialize(0.0, {"u": 3.0, "tau_ex": -2.0, "omega_b_0": 0.5, "max_step": max_step})
        return run(slave, steps, h, STATE)[-1]


def test_result_does_not_depend_on_the_communication_step(fmus):
    one_step = held_run(fmus, 1, 1e-2, 1e-3)
    hundred_steps = held_run(fmus, 100, 1e-4, 1e-3)
    # Richardson estimate of the RK4 error of the 1 ms substeps
    finer = held_run(fmus, 1, 1e-2, 5e-4)
    estimate = [abs(a - b) * 16 / 15 for a, b in zip(one_step, finer)]
    for a, b, err in zip(one_step, hundred_steps, estimate):
        assert abs(a - b) <= 1.5 * err + 1e-14
    assert max(estimate) < 1e-10


def test_fall_is_a_clean_discard_with_its_time(plant):
    plant.initialize(0.0)  # the paper's -10 deg tilt, no torque
    t, h = 0.0, 1e-2
    while plant.step(t, h):
        t += h
        assert t < 3.0
    assert 0.5 < t < 1.5
    assert "reached the ground" in plant.log[-1] and f"{t:.9g}" in plant.log[-1]
    assert abs(plant.get_one("theta_b")) < math.pi / 2
    # FMI 2.0: after a discarded step the slave is in StepFailed, where doStep is not allowed
    with pytest.raises(FmuError, match="fmi2DoStep: not allowed in state StepFailed"):
        plant.step(t, h)


def test_readme_plant_run_with_an_input_file(fmus):
    """The README's `fmpy simulate ... --input-file examples/plant_input.csv` run applies the CSV's torques."""
    from fmpy import simulate_fmu
    from fmpy.util import read_csv

    from wip_fmu.model import plant as equations
    from wip_fmu.model.parameters import TRUE_FRICTION

    csv = Path(__file__).parents[2] / "examples" / "plant_input.csv"
    result = simulate_fmu(
        str(fmus["WipPlant"]), start_values={"theta_b_0": 0.0}, input=read_csv(str(csv)), output_interval=1e-3
    )
    for t, u, tau_ex in [(0.2, -60.0, 0.0), (0.55, 0.0, 150.0), (0.7, 0.0, 0.0)]:
        k = int(round(t / 1e-3))
        state = tuple(result[name][k] for name in STATE)
        assert result["time"][k] == pytest.approx(t)
        assert result["alpha_w"][k] == pytest.approx(
            equations.accelerations(TRUE_BODY, TRUE_FRICTION, state, u, tau_ex)[0]
        )
