"""The master on FMI 3.0 slaves (issue: FMI 3.0): the paper's loop of FMI 3.0 FMUs, through
fmpy's fmi3 functions on the same per-step path as FMI 2.0, gives the FMI 2.0 loop's numbers;
FMUs of both versions connect (an FMI 2.0 Real to an FMI 3.0 Float64)."""

import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from wip_fmu.cosim.master import simulate
from wip_fmu.cosim.slave import Slave3, open_slave
from wip_fmu.scenario import bind, load

PAPER = Path(__file__).parents[2] / "scenarios" / "paper.toml"


@pytest.fixture(scope="module")
def fmi3(fmus3):
    return fmus3["WipPlant"].parent


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return next(iter(fmus.values())).parent


def run(folder, algorithm="gauss-seidel", **settings):
    setup = bind(load(PAPER).with_settings(**settings), folder)
    return simulate(setup.system, replace(setup.settings, algorithm=algorithm), setup.sources, setup.events)


@pytest.mark.parametrize(("step", "stop"), [(1e-3, 2.0), (1e-4, 10.0)])
def test_the_fmi3_loop_gives_the_fmi2_loops_theta_b(fmi3, fmu_dir, step, stop):
    three, two = run(fmi3, step=step, stop=stop), run(fmu_dir, step=step, stop=stop)
    assert three.complete and two.complete and three.columns == two.columns
    assert np.max(np.abs(three["plant.theta_b"] - two["plant.theta_b"])) <= 1e-9
    assert abs(three["plant.theta_b"][0]) > 0.17 and abs(three["plant.theta_b"][-1]) < 1e-3  # it settled


def test_fmus_of_both_versions_make_one_loop(fmi3, fmu_dir, tmp_path):
    """An FMI 2.0 plant with an FMI 3.0 observer and controller: Real and Float64 ports connected
    both ways, Gauss-Seidel and Jacobi, the same numbers as the all-FMI 2.0 loop."""
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    shutil.copy(fmu_dir / "WipPlant.fmu", mixed)
    for name in ("WipObserver", "WipController"):
        shutil.copy(fmi3 / f"{name}.fmu", mixed)
    for algorithm in ("gauss-seidel", "jacobi"):
        both, two = (run(folder, step=1e-3, stop=1.0, algorithm=algorithm) for folder in (mixed, fmu_dir))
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
