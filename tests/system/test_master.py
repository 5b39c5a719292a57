"""The master's rules: order and loops from declared dependencies, statuses, events, Jacobi."""

import numpy as np
import pytest

from wip_fmu.cosim.events import Event
from wip_fmu.cosim.master import simulate
from wip_fmu.cosim.settings import Settings
from wip_fmu.cosim.system import Component, Connection, Port, System, SystemConfigError
from wip_fmu.systems.paper import CONNECTIONS, PAPER


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return next(iter(fmus.values())).parent


def test_algebraic_loop_is_reported_with_its_variables(fmu_dir):
    system = PAPER.system(fmu_dir)
    connections = [c for c in system.connections if str(c.target) != "controller.omega_b"]
    loop = System(system.components, [*connections, Connection.parse("plant.alpha_b -> controller.omega_b")])
    with pytest.raises(SystemConfigError, match="algebraic loop") as error:
        loop.step_order()
    for port in ("controller.u", "plant.u", "plant.alpha_b", "controller.omega_b"):
        assert port in str(error.value)


@pytest.mark.parametrize(
    "text, reason",
    [
        ("plant.nope -> controller.theta_b", "no variable 'nope'"),
        ("plant.theta_b -> plant.theta_w", "not an input"),
        ("rover.theta_b -> controller.theta_b", "unknown component"),
        ("plant.theta_b controller.theta_b", "not a connection"),
    ],
)
def test_bad_connections_are_named(fmu_dir, text, reason):
    system = PAPER.system(fmu_dir)
    with pytest.raises(SystemConfigError, match=reason):
        System(system.components, [Connection.parse(text)])


def test_a_fall_stops_cleanly_and_keeps_the_results(fmu_dir):
    system = PAPER.system(fmu_dir, {"controller": {"u_max": 20.0}})
    result = simulate(system, Settings(stop=5.0, step=1e-3))
    assert result.status == "discarded" and "plant" in result.message and "reached the ground" in result.message
    # how it stopped, from the plant's state read after the discard (not from the log's words)
    assert result.stopped_by == "plant" and result.final["plant.ground_contact"] == 1.0
    assert 0.3 < result.stop_time < 5.0
    assert result["time"][-1] == pytest.approx(result.stop_time, abs=1e-3)
    assert np.all(np.abs(result["plant.theta_b"]) < np.pi / 2)


def test_an_event_changes_a_tunable_parameter(fmu_dir):
    system = PAPER.system(fmu_dir)
    result = simulate(
        system, Settings(stop=2.0, step=1e-3), events=[Event(1.0, Port.parse("controller.theta_b_desired"), 0.02)]
    )
    assert result.complete
    t, theta_b = result["time"], result["plant.theta_b"]
    assert abs(theta_b[t < 1.0][-1]) < 1e-3 and theta_b[-1] == pytest.approx(0.02, abs=1e-3)


def test_initial_torque_uses_initial_state_and_estimate(fmu_dir):
    result = simulate(PAPER.system(fmu_dir), Settings(stop=0.01, step=1e-3))
    # tau_d_hat(0) = z(0) + X q'(0) = 0 and s(0) = 0: u(0) is the nominal law at the initial tilt
    assert result["observer.tau_d1_hat"][0] == 0.0 and result["controller.s"][0] == 0.0
    assert result["controller.u"][0] == pytest.approx(-122.42794177352255, rel=1e-12)


def test_jacobi_runs_and_stays_close_to_gauss_seidel(fmu_dir):
    system = PAPER.system(fmu_dir)
    gs = simulate(system, Settings(stop=1.0, step=1e-4, output_interval=1e-3))
    jacobi = simulate(system, Settings(stop=1.0, step=1e-4, output_interval=1e-3, algorithm="jacobi"))
    assert gs.complete and jacobi.complete
    assert np.max(np.abs(gs["plant.theta_b"] - jacobi["plant.theta_b"])) < 5e-3


def test_integer_time_base(fmu_dir):
    result = simulate(PAPER.system(fmu_dir), Settings(stop=1.0, step=0.1))
    assert result["time"].tolist() == [k * 0.1 for k in range(11)]
    assert len(CONNECTIONS) == 10


def test_a_refused_event_value_stops_with_its_reason(fmu_dir):
    event = Event(0.5, Port.parse("controller.u_max"), -1.0)
    result = simulate(PAPER.system(fmu_dir), Settings(stop=1.0, step=1e-3), events=[event])
    assert result.status == "error" and "u_max = -1.0 refused at t = 0.5 s" in result.message
    assert result.stop_time == pytest.approx(0.5) and result["time"][-1] == pytest.approx(0.5)


def test_a_span_that_is_not_whole_steps_ends_with_a_shorter_step_at_stop(fmu_dir):
    """The plant alone with a source: 3 ms steps to 10 ms end with a 1 ms step; the plant integrates
    in max_step substeps whatever the step, so its state at 10 ms is that of 1 ms steps."""
    plant = System([Component("plant", fmu_dir / "WipPlant.fmu", {"omega_b_0": 0.5})], [])
    sources = {"plant.u": lambda t: 3.0, "plant.tau_ex": lambda t: -2.0}
    coarse = simulate(plant, Settings(stop=0.01, step=3e-3), sources)
    fine = simulate(plant, Settings(stop=0.01, step=1e-3), sources)
    assert coarse.complete and coarse.stop_time == 0.01
    assert coarse["time"].tolist() == pytest.approx([0.0, 0.003, 0.006, 0.009, 0.01], abs=1e-15)
    assert coarse["plant.theta_b"][-1] == pytest.approx(fine["plant.theta_b"][-1], abs=1e-12)
    with_interval = simulate(plant, Settings(stop=0.01, step=3e-3, output_interval=6e-3), sources)
    assert with_interval["time"].tolist() == pytest.approx([0.0, 0.006, 0.01], abs=1e-15)


def test_progress_is_reported_in_simulated_time(fmu_dir):
    seen = []
    simulate(PAPER.system(fmu_dir), Settings(stop=0.5, step=1e-4), progress=seen.append)
    assert seen == pytest.approx([k * 0.1 for k in range(5)])


def test_an_undriven_input_set_by_events_matches_the_same_input_as_a_source(fmu_dir):
    plant = System([Component("plant", fmu_dir / "WipPlant.fmu", {"theta_b_0": 0.0})], [])
    port = Port.parse("plant.u")
    by_events = simulate(plant, Settings(stop=0.1, step=1e-3), events=[Event(0.0, port, 5.0), Event(0.05, port, None)])
    by_source = simulate(plant, Settings(stop=0.1, step=1e-3), {"plant.u": lambda t: 5.0 if t < 0.05 - 1e-9 else 0.0})
    np.testing.assert_array_equal(by_events["plant.theta_b"], by_source["plant.theta_b"])
    assert by_events["plant.omega_w"][50] != by_events["plant.omega_w"][0]
