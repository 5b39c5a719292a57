"""[timing] on the paper's loop: the computation delay reaches the plant's torque exactly as many
steps late, a quantized measurement reaches the controller rounded, and every mistake in the
table is one line and exit 2 with nothing written."""

from __future__ import annotations

import numpy as np
import pytest

from wip_fmu.cli import main
from wip_fmu.results.store import read_table

RUN = "description = 'timing'\n[simulation]\nstop = 0.3\nstep = 1e-3\n"


def run(fmus, tmp_path, text: str):
    tmp_path.mkdir(exist_ok=True)
    scenario = tmp_path / "timing.toml"
    scenario.write_text(RUN + text)
    code = main(["run", str(scenario), "-o", str(tmp_path / "out"), "-q", "--fmus", str(fmus["WipPlant"].parent)])
    return code, tmp_path / "out"


def test_a_delay_of_whole_steps_shifts_the_torque_the_plant_applies(fmus, tmp_path):
    _, out = run(fmus, tmp_path, "[timing]\ndelay = 3e-3\n")
    table = read_table(out / "results.csv")
    applied, computed = table["plant.u_applied"], table["controller.u"]
    # over the step that ends at t_k the plant applies what the controller gave at t_(k-1) - 3 ms;
    # before the first value arrives, what its input started with (0)
    assert np.array_equal(applied[4:], computed[:-4]) and np.all(applied[:4] == 0.0)


def test_a_fraction_of_a_step_applies_the_two_values_for_their_parts(fmus, tmp_path):
    _, out = run(fmus, tmp_path, "[timing]\ndelay = 2.5e-3\n")
    table = read_table(out / "results.csv")
    applied, computed = table["plant.u_applied"], table["controller.u"]
    # the plant's step is split half way: at the end of the step to t_k it applies what came at
    # t_k - 1 ms - 2.5 ms, rounded down to a point: t_(k-3) (tests/unit/test_timing.py: both parts)
    assert np.array_equal(applied[3:], computed[:-3]) and np.all(applied[:3] == 0.0)


def test_a_quantized_measurement_reaches_the_controller_rounded(fmus, tmp_path):
    _, out = run(fmus, tmp_path, '[timing.quantization]\n"plant.theta_b" = 1e-3\n')
    table = read_table(out / "results.csv")
    # the controller's error is its sample of theta_b (the set point is 0): a multiple of 1e-3
    # as results.csv writes it (12 digits)
    e, theta_b = table["controller.e"], table["plant.theta_b"]
    assert np.allclose(e, 1e-3 * np.round(theta_b / 1e-3), rtol=0, atol=1e-12)
    assert not np.allclose(e, theta_b, rtol=0, atol=1e-6)


@pytest.mark.parametrize(
    "text, message",
    [
        ("[timing]\ndelay = -1e-3\n", "timing.delay: must be >= 0"),
        ("[timing]\ndelay = 'x'\n", "timing.delay: must be a number"),
        ("[timing]\njitter = 1e-4\n", "timing.seed: required with a jitter"),
        ("[timing]\njitter = 2e-3\nseed = 1\n", "timing.jitter: must be at most the step (0.001 s), got 0.002"),
        ("[timing]\njitter = -1e-4\nseed = 1\n", "timing.jitter: must be >= 0"),
        ("[timing]\njitter = 1e-4\nseed = -1\n", "timing.seed: must be >= 0"),
        ("[timing]\njitter = 1e-4\nseed = 1.5\n", "timing.seed: must be an integer"),
        ("[timing]\nlatency = 1e-4\n", "timing.latency: unknown key (expected: delay, jitter, seed, quantization)"),
        ('[timing.quantization]\n"plant.theta_b" = 0\n', "timing.quantization.plant.theta_b: must be > 0, got 0"),
        ('[timing.quantization]\n"plant.theta_b" = inf\n', "must be finite"),
        ('[timing.quantization]\n"controller.u" = 1e-3\n', "not a measured output"),
        ('[timing.quantization]\n"plant.nothing" = 1e-3\n', "not a measured output"),
        ("[timing.quantization]\ntheta_b = 1e-3\n", "is not a port"),
    ],
)
def test_a_mistake_in_timing_is_one_line_and_exit_2(fmus, tmp_path, capsys, text, message):
    code, out = run(fmus, tmp_path, text)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and message in err[0], err
    assert not out.exists()


def test_a_jittered_sample_lies_in_the_step_before_its_point_and_the_seed_reproduces_it(fmus, tmp_path):
    tables = []
    for name, seed in (("a", 4), ("b", 4), ("c", 5)):
        _, out = run(fmus, tmp_path / name, f"[timing]\njitter = 8e-4\nseed = {seed}\n")
        tables.append((out / "results.csv").read_bytes())
    assert tables[0] == tables[1] and tables[0] != tables[2]
    table = read_table(tmp_path / "a" / "out" / "results.csv")
    e, theta_b = table["controller.e"], table["plant.theta_b"]
    # the controller's error is its sample of theta_b at t_k - e_k, e_k in [0, 0.8 ms]: between
    # theta_b at t_(k-1) and at t_k wherever theta_b is monotonic over the two steps around
    low, high = np.minimum(theta_b[:-1], theta_b[1:]), np.maximum(theta_b[:-1], theta_b[1:])
    d = np.diff(theta_b)
    monotonic = np.concatenate([[False], d[1:] * d[:-1] > 0])
    inside = (e[1:] >= low - 1e-12) & (e[1:] <= high + 1e-12)
    assert monotonic.sum() > 250 and np.all(inside[monotonic]), np.flatnonzero(~inside & monotonic)
    assert e[0] == theta_b[0] and np.mean(e[1:] != theta_b[1:]) > 0.9


def test_no_jitter_with_a_seed_is_the_run_without_timing(fmus, tmp_path):
    _, a = run(fmus, tmp_path / "a", "[timing]\njitter = 0\nseed = 3\n")
    _, b = run(fmus, tmp_path / "b", "")
    assert (a / "results.csv").read_bytes() == (b / "results.csv").read_bytes()


def test_a_jitter_is_checked_against_the_step_the_run_takes(fmus, tmp_path, capsys):
    scenario = tmp_path / "j.toml"
    scenario.write_text(RUN + "[timing]\njitter = 8e-4\nseed = 1\n")  # at most the scenario's step, 1 ms
    code = main(
        [
            "run",
            str(scenario),
            "-o",
            str(tmp_path / "out"),
            "-q",
            "--step",
            "5e-4",
            "--fmus",
            str(fmus["WipPlant"].parent),
        ]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "timing.jitter: must be at most the step (0.0005 s), got 0.0008" in err[0]
    assert not (tmp_path / "out").exists()
