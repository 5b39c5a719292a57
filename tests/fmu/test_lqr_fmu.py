"""WipLqr alone through fmpy: u = -K x with the inputs last set, the limit, the refusals."""

import math

import pytest

from wip_fmu.cosim.slave import FmuError, Slave

from .helpers import run


@pytest.fixture()
def lqr(fmus):
    slave = Slave(fmus["WipLqr"], "lqr")
    yield slave
    slave.free()


def test_u_is_minus_k_x_at_each_point(lqr):
    k = (-10.0, -900.0, -20.0, -400.0)
    lqr.set(dict(zip(("k1", "k2", "k3", "k4"), k)))
    lqr.initialize()

    def state(i, t):
        return {"theta_w": math.sin(t), "theta_b": 0.1 * math.cos(3 * t), "omega_w": 2.0 * t, "omega_b": -0.3}

    rows = run(lqr, 20, 1e-3, ["u", "u_demand"], state)
    for i, (u, demand) in enumerate(rows):
        x = state(i, i * 1e-3).values()
        assert u == demand == pytest.approx(-sum(g * v for g, v in zip(k, x)), rel=1e-14)


def test_the_limit_clips_u_and_keeps_the_demand(lqr):
    lqr.set({"u_max": 50.0})
    lqr.initialize()
    lqr.set({"theta_b": 0.2})
    rows = run(lqr, 1, 1e-3, ["u", "u_demand"])
    assert rows[0][1] > 400.0 and rows[0][0] == 50.0


def test_a_negative_limit_is_refused(lqr):
    with pytest.raises(FmuError, match="u_max = -1.0 refused"):
        lqr.set({"u_max": -1.0})
