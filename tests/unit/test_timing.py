"""The controller's computation delay, the jitter of its sampling and the quantization of
measurements, applied by the master (cosim/timing.py), on fake slaves against the recurrences they
must give on x' = u, u = -g x: a delay of whole steps and of fractions of one (the plant's step
split where the value changes), samples taken early by offsets drawn from the seed (with and
without a delay), and a quantized measurement, exactly."""

from __future__ import annotations

import random

import numpy as np
import pytest

from wip_fmu.cosim.algorithms import ALGORITHMS
from wip_fmu.cosim.master import simulate
from wip_fmu.cosim.settings import Settings
from wip_fmu.cosim.system import Port
from wip_fmu.cosim.timing import Timing

from .fake_slave import FakeModel, FakeSystem

X0, G, H, N = 1.0, 2.0, 0.1, 12


def loop() -> FakeSystem:
    def advance(values, _t, h):
        values["x_state"] += h * values["u"]

    plant = FakeModel({"u": 0.0}, ["x"], {"x": []}, lambda v: {"x": v["x_state"]}, advance, state={"x_state": X0})
    ctrl = FakeModel({"x": 0.0}, ["u"], {"u": ["x"]}, lambda v: {"u": -G * v["x"]}, lambda *_: None)
    return FakeSystem({"ctrl": ctrl, "plant": plant}, ["plant.x -> ctrl.x", "ctrl.u -> plant.u"])


def run(fake: FakeSystem, timing: Timing, algorithm: str = "gauss-seidel"):
    result = simulate(fake.system, Settings(stop=N * H, step=H, algorithm=algorithm), opener=fake.opener, timing=timing)
    assert result.complete and result.executor == ("python" if timing.active else "compiled"), result.message
    return result


def delayed(delay: float) -> Timing:
    return Timing(delay, frozenset({Port("plant", "u")}))


def expected(delay: float) -> np.ndarray:
    """x at each point: over the step from t_k the plant gets u_j = -G x_j of the points j whose
    value acts then, each for the part of the step it acts (0 before the first arrives)."""
    x = [X0]
    for k in range(N):

        def u(j: int) -> float:
            return -G * x[j] if j >= 0 else 0.0

        whole, fraction = divmod(delay / H, 1.0)
        m = int(round(whole)) if abs(fraction - 1.0) > 1e-9 else int(round(whole)) + 1
        fraction = 0.0 if abs(fraction - 1.0) < 1e-9 or fraction < 1e-9 else fraction
        x.append(x[k] + H * (fraction * u(k - m - 1) + (1.0 - fraction) * u(k - m)))
    return np.array(x)


@pytest.mark.parametrize("delay", [0.0, H, 2 * H, 0.5 * H, 1.25 * H, 0.3 * H])
def test_a_delay_acts_exactly_for_whole_steps_and_fractions(delay):
    result = run(loop(), delayed(delay))
    np.testing.assert_allclose(result["plant.x"], expected(delay), rtol=1e-13, atol=1e-15)


def test_a_fraction_of_a_step_splits_the_plants_step_there_and_sets_the_value_between():
    fake = loop()
    run(fake, delayed(0.25 * H))
    plant = [c for c in fake.calls if c[0] == "plant" and c[1] in ("doStep", "set")]
    plant = plant[[c[1] for c in plant].index("doStep") :][:6]  # from the first step on
    assert [c[1] for c in plant] == ["doStep", "set", "doStep", "set", "doStep", "set"]
    assert plant[0][2:] == (pytest.approx(0.0), pytest.approx(0.25 * H))
    assert plant[2][2:] == (pytest.approx(0.25 * H), pytest.approx(0.75 * H))
    assert plant[1][2] == {"u": -G * X0}  # from t = 0.25 h: the value computed at t = 0


def test_without_a_delay_the_loop_is_the_one_without_timing():
    a = run(loop(), Timing())
    b = simulate(loop().system, Settings(stop=N * H, step=H), opener=loop().opener)
    assert np.array_equal(a.data, b.data)


@pytest.mark.parametrize("algorithm", list(ALGORITHMS))
def test_a_quantized_measurement_reaches_the_controller_rounded_to_its_resolution(algorithm):
    q = 0.037
    result = run(loop(), Timing(quantization={Port("plant", "x"): q}), algorithm)
    x, u = result["plant.x"], result["ctrl.u"]
    if algorithm == "gauss-seidel":  # u at a point is computed from x at that point
        assert list(u) == [-G * (q * round(v / q)) for v in x]
    else:  # Jacobi: from x at the point before
        assert list(u[1:]) == [-G * (q * round(v / q)) for v in x[:-1]]
    assert any(q * round(v / q) != v for v in x)  # it did round


def jittered(jitter: float, seed: int, delay: float = 0.0, quantization: float = 0.0) -> Timing:
    measured, levels = Port("plant", "x"), {Port("plant", "x"): quantization} if quantization else {}
    return Timing(delay, frozenset({Port("plant", "u")}), levels, jitter, seed, frozenset({measured}))


def sampled_loop(delay: float, jitter: float, seed: int, q: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(x at each point, u at each point) when the controller samples x at t_k - e_k (e_0 = 0,
    e_k uniform in [0, jitter] drawn in order from random.Random(seed)), rounded to q when q > 0,
    and u_j acts on the plant from t_j + delay until t_(j+1) + delay: x integrated exactly, piece
    by piece."""
    rng, u = random.Random(seed), []

    def x_at(tau: float) -> float:
        return X0 + sum(uj * max(0.0, min((j + 1) * H + delay, tau) - (j * H + delay)) for j, uj in enumerate(u))

    for k in range(N + 1):
        offset = rng.uniform(0.0, jitter) if k else 0.0
        sample = x_at(k * H - offset)
        u.append(-G * (q * round(sample / q) if q else sample))
    return np.array([x_at(k * H) for k in range(N + 1)]), np.array(u)


@pytest.mark.parametrize("delay", [0.0, H, 0.4 * H, 1.7 * H])
@pytest.mark.parametrize("jitter", [0.3 * H, H])
def test_a_jittered_sample_is_the_plants_output_at_its_early_instant(delay, jitter):
    result = run(loop(), jittered(jitter, 7, delay))
    x, u = sampled_loop(delay, jitter, 7)
    np.testing.assert_allclose(result["plant.x"], x, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(result["ctrl.u"], u, rtol=1e-12, atol=1e-14)


def test_jitter_is_reproduced_by_its_seed_and_changed_by_another():
    a, b, c = (run(loop(), jittered(0.5 * H, seed)) for seed in (1, 1, 2))
    assert np.array_equal(a.data, b.data) and not np.array_equal(a.data, c.data)


def test_a_jittered_step_is_cut_at_the_sampling_instant_and_reads_the_measurement_there():
    fake = loop()
    run(fake, jittered(0.5 * H, 3))
    plant = [c for c in fake.calls if c[0] == "plant" and c[1] in ("doStep", "get")]
    plant = plant[[c[1] for c in plant].index("doStep") :][:3]  # the first step
    offset = random.Random(3).uniform(0.0, 0.5 * H)
    assert [c[1] for c in plant] == ["doStep", "get", "doStep"]
    assert plant[0][2:] == (pytest.approx(0.0), pytest.approx(H - offset))
    assert plant[2][2:] == (pytest.approx(H - offset), pytest.approx(offset))


def test_a_jittered_and_quantized_measurement_is_the_sample_rounded():
    q = 0.037
    result = run(loop(), jittered(0.6 * H, 5, quantization=q))
    x, u = sampled_loop(0.0, 0.6 * H, 5, q)
    np.testing.assert_allclose(result["plant.x"], x, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(result["ctrl.u"], u, rtol=1e-12, atol=1e-14)
    assert not np.allclose(u, sampled_loop(0.0, 0.6 * H, 5)[1])  # it did round


def test_under_jacobi_a_jittered_sample_reaches_the_controller_a_step_later():
    result = run(loop(), jittered(0.5 * H, 9), "jacobi")
    x = result["plant.x"]
    # u at point k is computed from the sample of point k - 1, taken in the step before it
    rng = random.Random(9)
    offsets = [0.0] + [rng.uniform(0.0, 0.5 * H) for _ in range(N)]
    slope = np.diff(x) / H  # the plant's u over each step (constant in Jacobi)
    samples = [x[0]] + [x[k] - offsets[k] * slope[k - 1] for k in range(1, N)]
    np.testing.assert_allclose(result["ctrl.u"][1:], [-G * s for s in samples], rtol=1e-12, atol=1e-14)
