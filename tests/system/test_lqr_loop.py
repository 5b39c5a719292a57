"""The LQR baseline in the loop, selected in a scenario, against the linear model it was designed on."""

import numpy as np
import pytest
from scipy.linalg import expm

from wip_fmu.cosim.master import simulate
from wip_fmu.lqr_design import gains, linearized
from wip_fmu.model.parameters import NOMINAL_BODY
from wip_fmu.scenario import ScenarioError, bind, load

EXACT_PLANT = "[plant]\nm_b = 100.0\nI_b = 84.6045\nl = 0.7\nD_b = 0.0\nD_w = 0.0\n"


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return next(iter(fmus.values())).parent


def scenario(tmp_path, text):
    path = tmp_path / "s.toml"
    path.write_text(
        "[simulation]\nstop = 3.0\nstep = 1e-4\noutput_interval = 1e-3\n[system]\ncontroller = 'lqr'\n" + text
    )
    return path


def test_a_small_tilt_follows_the_linear_closed_loop(fmu_dir, tmp_path):
    """Plant = nominal model, no friction, 0.02 rad: the nonlinear terms are O(theta^3), the sampling O(h)."""
    setup = bind(load(scenario(tmp_path, EXACT_PLANT + "[initial]\ntheta_b = 0.02\n")), fmu_dir)
    result = simulate(setup.system, setup.settings, setup.sources, setup.events)
    assert result.complete
    a, b = linearized(NOMINAL_BODY)
    k = np.array(gains(NOMINAL_BODY)).reshape(1, 4)
    x0 = np.array([0.0, 0.02, 0.0, 0.0])
    linear = np.array([(expm((a - b @ k) * t) @ x0)[1] for t in result["time"]])
    assert np.max(np.abs(result["plant.theta_b"] - linear)) < 2e-4
    np.testing.assert_allclose(result["controller.u"][0], -(k @ x0)[0], rtol=1e-12)


def test_weights_and_explicit_gains(fmu_dir, tmp_path):
    setup = bind(
        load(scenario(tmp_path, "[lqr]\nq = [1.0, 10.0, 1.0, 1.0]\nr = 0.01\n[controller]\nk1 = -5.0\n")), fmu_dir
    )
    controller = setup.parameters("controller")
    expected = gains(NOMINAL_BODY, (1.0, 10.0, 1.0, 1.0), 0.01)
    assert controller["k1"] == -5.0  # given in [controller]: kept
    assert [controller[f"k{i}"] for i in (2, 3, 4)] == pytest.approx(expected[1:], rel=1e-12)
    nominal = bind(load(scenario(tmp_path, "[nominal]\nm_b = 120.0\n")), fmu_dir).parameters("controller")
    assert nominal["k2"] != pytest.approx(gains(NOMINAL_BODY)[1], rel=1e-3)  # the gains follow [nominal]


def test_weights_without_the_lqr_are_refused(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text("[lqr]\nr = 0.1\n")
    with pytest.raises(ScenarioError, match=r'lqr: a table of \[system\] controller = "lqr", not of "tsmc"'):
        load(path)


def test_the_observer_still_runs_beside_the_lqr(fmu_dir, tmp_path):
    setup = bind(load(scenario(tmp_path, "[initial]\ntheta_b = -0.1\n")), fmu_dir)
    result = simulate(setup.system, setup.settings, setup.sources, setup.events)
    assert "observer.tau_d1_hat" in result.columns and result.complete
    assert abs(result["plant.theta_b"][-1]) < 1e-2
