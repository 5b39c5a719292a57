"""The runtime's value cache (native/value_cache.c): the Real inputs a host sets are held in C
until the slave needs them and the outputs are handed out from C. A host must not be able to tell:
every read after a set sees the set, and every call that reaches the slave otherwise (an FMU
state, a parameter) sees the inputs set before it. Checked against the controller's law written
out independently (test_controller_fmu.law)."""

import pytest

from wip_fmu.cosim.slave import Slave

from .test_controller_fmu import OUTPUTS, law

A = {"theta_b": -0.15, "omega_b": 0.2, "tau_d1_hat": 200.0, "tau_d2_hat": -30.0}
B = {"theta_b": -0.05, "omega_b": -0.4, "tau_d1_hat": 150.0, "tau_d2_hat": 12.0}
H = 1e-3


def started(slave: Slave) -> None:
    slave.initialize(0.0, dict(A))
    # past T_f = 0.5 s the law no longer depends on the initial plan: each read is law(t, inputs)
    for k in range(600):
        assert slave.step(k * H, H)


def expected(inputs: dict) -> dict:
    return law(0.6, *inputs.values(), -0.15, 0.2)


def test_a_read_after_a_set_sees_it_without_a_step_between(fmus):
    with Slave(fmus["WipController"], "controller") as slave:
        started(slave)
        for inputs in (B, A, B):  # direct feedthrough: each set changes the next read
            slave.set(inputs)
            assert dict(zip(OUTPUTS, slave.get(OUTPUTS))) == pytest.approx(expected(inputs), rel=1e-12)
        slave.set({"theta_b": A["theta_b"]})  # one input of four: the others stay as set
        assert slave.get_one("u") == pytest.approx(expected({**B, "theta_b": A["theta_b"]})["u"], rel=1e-12)


def test_an_fmu_state_holds_the_inputs_set_before_it_was_saved(fmus):
    with Slave(fmus["WipController"], "controller") as slave:
        started(slave)  # the slave has taken A
        slave.set(B)  # held, not yet taken: the state must hold B all the same
        state = slave.get_state()
        data = slave.serialize_state(state)
        slave.set(A)
        assert slave.get_one("u") == pytest.approx(expected(A)["u"], rel=1e-12)
        slave.set_state(state)
        assert dict(zip(OUTPUTS, slave.get(OUTPUTS))) == pytest.approx(expected(B), rel=1e-12)
        slave.set(A)
        slave.set_state(slave.deserialize_state(data))
        assert slave.get_one("u") == pytest.approx(expected(B)["u"], rel=1e-12)


def test_a_parameter_set_after_an_input_sees_the_input(fmus):
    with Slave(fmus["WipController"], "controller") as slave:
        started(slave)
        slave.set(B)
        slave.set({"u_max": 1.0})  # a parameter: the slave itself takes it, after the held inputs
        u, demand = slave.get(["u", "u_demand"])
        assert demand == pytest.approx(expected(B)["u"], rel=1e-12) and abs(demand) > 1.0
        assert u == pytest.approx(1.0 if demand > 0 else -1.0)


def test_an_input_the_slave_refuses_is_refused_at_once_with_its_message(fmus):
    from wip_fmu.cosim.slave import FmuError

    with Slave(fmus["WipController"], "controller") as slave:
        started(slave)
        slave.set(B)
        with pytest.raises(FmuError, match="fmi2SetReal returned error"):
            slave.set({"theta_b": float("nan")})  # not finite: the slave's own check refuses it
        assert "theta_b" in slave.log[-1]
