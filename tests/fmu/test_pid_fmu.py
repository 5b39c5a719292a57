"""WipPid alone through fmpy: the law with the inputs last set and its memory advanced over each
step, recomputed here by hand; the limit with its anti-windup; the refusals."""

import math

import pytest

from wip_fmu.cosim.slave import FmuError, Slave

from .helpers import run

H = 1e-3


@pytest.fixture()
def pid(fmus):
    slave = Slave(fmus["WipPid"], "pid")
    yield slave
    slave.free()


def measured(k, t):
    return {"theta_b": 0.1 * math.cos(3 * t), "omega_w": 2.0 * math.sin(5 * t)}


def by_hand(gains, steps, u_max=0.0):
    """(u, u_demand) after each step: e = theta_b + k_w omega_w, I += h (k_i e + (u - v) / T_t),
    x_d -> theta_b with e^(-h/T_d), v = k_p e + I + k_d (theta_b - x_d) / T_d, all at the inputs
    set before the step."""
    k_p, k_i, k_d, T_d, T_t, k_w = (gains[n] for n in ("k_p", "k_i", "k_d", "T_d", "T_t", "k_w"))
    integral, filtered = 0.0, measured(0, 0.0)["theta_b"]
    rows = []
    for k in range(steps):
        now = measured(k, k * H)
        e = now["theta_b"] + k_w * now["omega_w"]
        v = k_p * e + integral + k_d * (now["theta_b"] - filtered) / T_d
        u = max(-u_max, min(u_max, v)) if u_max > 0 else v
        integral += H * (k_i * e + (u - v) / T_t)
        filtered = now["theta_b"] + (filtered - now["theta_b"]) * math.exp(-H / T_d)
        e = now["theta_b"] + k_w * now["omega_w"]
        v = k_p * e + integral + k_d * (now["theta_b"] - filtered) / T_d
        rows.append((max(-u_max, min(u_max, v)) if u_max > 0 else v, v))
    return rows


@pytest.mark.parametrize("u_max", [0.0, 150.0])
def test_u_is_the_pid_of_the_inputs_last_set(pid, u_max):
    gains = {"k_p": 2000.0, "k_i": 5000.0, "k_d": 400.0, "T_d": 0.01, "T_t": 0.1, "k_w": 0.02}
    pid.set({**gains, "u_max": u_max})
    pid.initialize(0.0)
    pid.set(measured(0, 0.0))
    rows = run(pid, 200, H, ["u", "u_demand"], measured)
    expected = by_hand(gains, 200, u_max)
    assert rows == [pytest.approx(list(row), rel=1e-12, abs=1e-9) for row in expected]
    if u_max:
        assert max(abs(u) for u, _ in rows) == u_max and max(abs(v) for _, v in rows) > u_max


def test_before_any_step_u_is_the_proportional_part(pid):
    pid.initialize(0.0)
    pid.set({"theta_b": -0.2, "omega_w": 1.0})
    gains = pid.get(["k_p", "k_w"])
    assert pid.get(["u"]) == [pytest.approx(gains[0] * (-0.2 + gains[1] * 1.0), rel=1e-15)]


@pytest.mark.parametrize(
    "name, value, reason",
    [("T_d", -0.01, "must be > 0"), ("T_t", 0.0, "must be > 0"), ("k_p", math.nan, "finite"), ("k_w", math.inf, "")],
)
def test_a_bad_gain_is_refused_with_its_name(pid, name, value, reason):
    with pytest.raises(FmuError, match=f"{name} = {value!r} refused") as error:
        pid.set({name: value})
    assert reason in str(error.value)
