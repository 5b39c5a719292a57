"""The disturbance kinds against their defining formulas and the properties they promise."""

import math

import numpy as np
import pytest

from wip_fmu.model import disturbances as dist


def test_sine_is_eq_32_at_quarter_periods():
    sine = dist.Sine(amplitude=222.5, omega=2.0, phase=math.pi / 2, offset=1.0)
    # sin(2 t + pi/2) = cos(2 t): 1, 0, -1 at t = 0, pi/4, pi/2
    assert sine.value_at(0.0) == pytest.approx(223.5)
    assert sine.value_at(math.pi / 4) == pytest.approx(1.0)
    assert sine.value_at(math.pi / 2) == pytest.approx(-221.5)


def test_step_pulse_and_ramp_edges():
    step = dist.Step(time=1.0, value=5.0)
    assert (step.value_at(0.999), step.value_at(1.0), step.value_at(7.0)) == (0.0, 5.0, 5.0)
    pulse = dist.Pulse(start=3.0, duration=0.2, value=400.0)
    assert [pulse.value_at(t) for t in (2.99, 3.0, 3.1, 3.2, 3.3)] == [0.0, 400.0, 400.0, 0.0, 0.0]
    ramp = dist.Ramp(start=1.0, slope=10.0, end=3.0)
    assert [ramp.value_at(t) for t in (0.5, 1.0, 2.0, 3.0, 9.0)] == pytest.approx([0.0, 0.0, 10.0, 20.0, 20.0])
    assert dist.Ramp(start=0.0, slope=-2.0).value_at(100.0) == pytest.approx(-200.0)


def test_chirp_sweeps_its_frequency_band():
    chirp = dist.Chirp(amplitude=1.0, f0=1.0, f1=5.0, start=2.0, duration=4.0)
    t = np.linspace(2.0, 6.0, 400_001)
    values = np.array([chirp.value_at(x) for x in t])
    # zero crossings: twice the number of cycles, the integral of f over the sweep = (f0 + f1) / 2 * duration
    crossings = np.count_nonzero(np.diff(np.sign(values[1:-1])) != 0)
    assert crossings == pytest.approx(2 * 3.0 * 4.0, abs=1)
    assert chirp.value_at(1.99) == 0.0 and chirp.value_at(6.01) == 0.0
    assert np.max(np.abs(values)) == pytest.approx(1.0, abs=1e-6)


def test_noise_has_its_std_and_no_power_above_its_band():
    noise = dist.Noise(std=20.0, bandwidth=5.0, seed=7, lines=64)
    period = noise.lines / noise.bandwidth
    n = 4096  # more than twice the highest line per period: the samples see the lines orthogonal
    t = np.arange(n) * period / n
    values = np.array([noise.value_at(x) for x in t])
    assert np.std(values) == pytest.approx(20.0, rel=1e-9)
    assert abs(np.mean(values)) < 1e-9
    spectrum = np.abs(np.fft.rfft(values)) ** 2
    frequencies = np.fft.rfftfreq(n, period / n)
    assert spectrum[frequencies > 5.0 + 1e-9].sum() < 1e-12 * spectrum.sum()
    assert noise.value_at(period + 0.123) == pytest.approx(noise.value_at(0.123), abs=1e-9)


def test_noise_is_reproducible_from_its_seed():
    first, again, other = (dist.Noise(1.0, 2.0, seed) for seed in (3, 3, 4))
    times = [0.1 * k for k in range(50)]
    assert [first.value_at(t) for t in times] == [again.value_at(t) for t in times]
    assert [first.value_at(t) for t in times] != [other.value_at(t) for t in times]


def test_table_interpolates_holds_its_ends_and_steps_at_a_repeated_time():
    table = dist.Table((0.0, 1.0, 2.0, 2.0, 3.0), (0.0, 10.0, 10.0, -5.0, 5.0))
    assert table.value_at(-1.0) == 0.0
    assert table.value_at(0.25) == pytest.approx(2.5)
    assert table.value_at(1.999) == pytest.approx(10.0)
    assert table.value_at(2.0) == -5.0
    assert table.value_at(2.5) == pytest.approx(0.0)
    assert table.value_at(10.0) == 5.0


@pytest.mark.parametrize("times, values", [((0.0, 1.0), (1.0,)), ((), ()), ((1.0, 0.5), (0.0, 0.0))])
def test_bad_tables_are_refused(times, values):
    with pytest.raises(ValueError):
        dist.Table(times, values)


def test_sum_adds_its_components():
    parts = (dist.Step(0.0, 1.0), dist.Pulse(1.0, 1.0, 2.0), dist.Sine(3.0, 1.0))
    total = dist.Sum(parts)
    for t in (0.5, 1.5, 2.5):
        assert total(t) == pytest.approx(sum(p.value_at(t) for p in parts))
    assert dist.Sum()(1.0) == 0.0


def test_plain_data_gives_back_the_same_disturbance():
    import json

    total = dist.Sum(
        (
            dist.Sine(3.0, 2.0, 0.5, 1.0),
            dist.Step(1.0, 2.0),
            dist.Pulse(1.0, 0.5, 3.0),
            dist.Ramp(0.0, 1.0, 2.0),
            dist.Chirp(1.0, 0.1, 2.0, 0.0, 3.0),
            dist.Noise(2.0, 5.0, 11),
            dist.Table((0.0, 1.0, 1.0), (0.0, 1.0, -1.0)),
        )
    )
    again = dist.from_data(json.loads(json.dumps(dist.to_data(total))))
    assert again == total
    assert [again(t) for t in (0.3, 1.0, 1.7, 2.9)] == [total(t) for t in (0.3, 1.0, 1.7, 2.9)]
