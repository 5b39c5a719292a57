"""The three FMUs in closed loop against the monolithic continuous-time reference (paper.toml's case)."""

import numpy as np
import pytest

from wip_fmu.cosim.master import simulate
from wip_fmu.cosim.settings import Settings
from wip_fmu.model import observer, plant
from wip_fmu.model.parameters import NOMINAL_BODY, TRUE_BODY, TRUE_FRICTION
from wip_fmu.reference import ClosedLoop, paper_disturbance, simulate_reference
from wip_fmu.systems.paper import PAPER

DISTURBANCE = paper_disturbance()


def true_tau_d(ref, i, tau_ex):
    state = tuple(ref[name][i] for name in ("theta_w", "theta_b", "omega_w", "omega_b"))
    alpha = plant.accelerations(TRUE_BODY, TRUE_FRICTION, state, ref["u"][i], tau_ex)
    return observer.equivalent_disturbance(NOMINAL_BODY, state[1], state[3], alpha, ref["u"][i])


@pytest.fixture(scope="module")
def system(fmus):
    return PAPER.system(next(iter(fmus.values())).parent)


@pytest.fixture(scope="module")
def runs(system):
    """The paper's scenario over 10 s at two communication steps, with the reference at the same times."""
    out = {}
    for h in (1e-3, 1e-4):
        result = simulate(
            system, Settings(stop=10.0, step=h, output_interval=1e-3), {"plant.tau_ex": lambda t: float(DISTURBANCE(t))}
        )
        assert result.complete, result.message
        out[h] = result
    out["reference"] = simulate_reference(ClosedLoop(), DISTURBANCE, 10.0, out[1e-3]["time"])
    return out


def test_gauss_seidel_order_follows_the_dependencies(system):
    assert system.step_order() == ["plant", "observer", "controller"]


@pytest.mark.slow
@pytest.mark.parametrize("h, bound", [(1e-3, 2e-3), (1e-4, 1e-4)])
def test_theta_b_matches_the_reference(runs, h, bound):
    assert np.max(np.abs(runs[h]["plant.theta_b"] - runs["reference"]["theta_b"])) < bound


def test_converges_at_first_order(runs):
    err = {h: np.max(np.abs(runs[h]["plant.theta_b"] - runs["reference"]["theta_b"])) for h in (1e-3, 1e-4)}
    assert np.log10(err[1e-3] / err[1e-4]) == pytest.approx(1.0, abs=0.25)


def test_behaviour_listed_in_model_md(runs):
    r, ref = runs[1e-4], runs["reference"]
    t = r["time"]
    after = t >= 0.6
    assert np.max(np.abs(r["plant.theta_b"][after])) < 2e-4
    assert np.max(np.abs(r["controller.s"][t > 0.05])) <= 0.01
    assert np.all(np.abs(r["controller.s"][t > 0.05]) <= 0.01)
    # tau_d1_hat tracks the true equivalent disturbance (about 225 N.m) to about 1 N.m, eq. (7)
    tau_d1 = np.array([true_tau_d(ref, i, float(DISTURBANCE(ti)))[0] for i, ti in enumerate(t)])
    assert np.max(np.abs(tau_d1[after])) > 200
    assert np.max(np.abs(r["observer.tau_d1_hat"][after] - tau_d1[after])) < 1.5
    # theta_w settles at a constant (not zero), theta_w' decays
    assert abs(r["plant.omega_w"][-1]) < 0.05 * np.max(np.abs(r["plant.omega_w"]))
    assert abs(r["plant.theta_w"][-1]) > 0.1


@pytest.mark.slow
def test_an_observer_that_holds_its_inputs_misses_the_target(fmus, runs):
    """The issue's warning, measured: a zero-order hold of the measured inputs loses the rates between
    samples in X q' and ends near 1e-3 rad at 0.1 ms, ten times the interpolating observer's bound."""
    held = PAPER.system(next(iter(fmus.values())).parent, {"observer": {"hold_inputs": True}})
    result = simulate(
        held, Settings(stop=10.0, step=1e-4, output_interval=1e-3), {"plant.tau_ex": lambda t: float(DISTURBANCE(t))}
    )
    error = np.max(np.abs(result["plant.theta_b"] - runs["reference"]["theta_b"]))
    interpolated = np.max(np.abs(runs[1e-4]["plant.theta_b"] - runs["reference"]["theta_b"]))
    assert error > 5e-4 and error > 20 * interpolated
