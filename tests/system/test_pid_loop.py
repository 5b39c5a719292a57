"""The PID baseline's loop (``[system] controller = "pid"``, scenarios/pid.toml): the co-simulation
against a monolithic solution of the plant's equations with the same law sampled at the same step,
its metrics and figures, and what a user's bad gains give."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from wip_fmu.cli import main
from wip_fmu.model import pid, plant
from wip_fmu.model.integrator import rk4_step
from wip_fmu.model.parameters import TRUE_BODY, TRUE_FRICTION
from wip_fmu.model.pid import PidGains

SCENARIO = Path(__file__).parents[2] / "scenarios" / "pid.toml"
H, STOP = 1e-3, 3.0


def run(fmus, out: Path, *options: str) -> int:
    fmu_dir = str(fmus["WipPlant"].parent)
    return main(
        [
            "run",
            str(SCENARIO),
            "-q",
            "-o",
            str(out),
            "--fmus",
            fmu_dir,
            "--step",
            repr(H),
            "--stop",
            repr(STOP),
            *options,
        ]
    )


def monolithic(gains: PidGains, theta_b0: float) -> np.ndarray:
    """theta_b at every step of the plant's RK4 (one substep of H: the plant's max_step) with the
    PID's torque and eq. (32)'s torque held over each step, as the master holds them."""
    amplitude = TRUE_BODY.m_b * TRUE_BODY.g * TRUE_BODY.l / 3
    x, state, pitch = (0.0, theta_b0, 0.0, 0.0), pid.start(theta_b0), [theta_b0]
    for k in range(round(STOP / H)):
        out = pid.law(gains, state, x[1], x[2])
        tau = amplitude * math.sin(2.0 * k * H + math.pi / 2)
        x = rk4_step(lambda t, s, u=out.u, tau=tau: plant.derivative(TRUE_BODY, TRUE_FRICTION, s, u, tau), k * H, x, H)
        state = pid.advance(gains, state, out, H)
        pitch.append(x[1])
    return np.array(pitch)


def test_the_loop_is_the_monolithic_solution_and_stays_up(fmus, tmp_path):
    assert run(fmus, tmp_path / "run", "--plot") == 0
    table = np.genfromtxt(tmp_path / "run" / "results.csv", delimiter=",", names=True)
    expected = monolithic(PidGains(), -0.1745)
    assert np.max(np.abs(table["planttheta_b"] - expected)) < 1e-9
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    metrics = summary["metrics"]
    assert metrics["fell"] is False and metrics["max_abs_theta_b_after_1s"] < 0.05
    assert metrics["max_abs_u"] == pytest.approx(5000.0 * 0.1745, rel=0.05)  # the first sample's k_p e
    assert summary["unmeasured"] == {
        "boundary_layer_time": "the pid loop has no sliding variable with a boundary layer"
    }
    assert (tmp_path / "run" / "overview.png").stat().st_size > 10_000


def test_gains_that_destabilize_the_loop_are_a_fall_not_an_error(fmus, tmp_path, capsys):
    assert run(fmus, tmp_path / "run", "--set", "controller.k_p=-5000") == 1
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["metrics"]["fell"] is True and summary["status"] == "discarded"
    assert "FAIL: does not fall" in capsys.readouterr().out


@pytest.mark.parametrize(
    "setting, words",
    [
        ("controller.T_d=-0.01", "controller.T_d"),
        ("controller.k_i='fast'", "controller.k_i"),
        ("controller.k_p=nan", "controller.k_p"),
    ],
)
def test_a_bad_gain_is_one_line_and_exit_2(fmus, tmp_path, capsys, setting, words):
    assert run(fmus, tmp_path / "run", "--set", setting) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err, err
    assert not (tmp_path / "run").exists()
