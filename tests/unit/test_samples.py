"""model/samples.py: which two samples of the pitch can be two points of one motion."""

import math

import pytest

from wip_fmu.model.samples import continues


@pytest.mark.parametrize("h", [1e-4, 1e-3, 1e-2, 0.1])
def test_every_step_of_a_smooth_motion_continues(h):
    """theta_b = A sin(w t) + B cos(2 w t), its rate exact: every step of it continues, whatever h
    up to a tenth of the motion's period."""
    a, b, w = 0.2, 0.05, 2.0

    def sample(t):
        return a * math.sin(w * t) + b * math.cos(2 * w * t), a * w * math.cos(w * t) - 2 * b * w * math.sin(2 * w * t)

    for k in range(int(3.0 / h)):
        assert continues(*sample(k * h), *sample((k + 1) * h), h), k * h


def test_a_body_at_rest_continues():
    assert continues(-0.1745, 0.0, -0.1745, 0.0, 1e-3)


def test_a_jump_from_zero_or_a_start_value_to_the_plant_does_not():
    """A host that left the inputs at 0 (or at their start values) until it set the plant's sample."""
    assert not continues(0.0, 0.0, -0.1745, 0.01, 1e-3)
    assert not continues(-0.1745, 0.0, -0.35, 0.0, 1e-3)  # the start value was the paper's tilt, the plant's is 20 deg


def test_the_margin_is_twice_the_larger_rate():
    h, rate = 1e-3, 0.5
    assert continues(0.0, rate, 2.0 * h * rate, 0.0, h)
    assert not continues(0.0, rate, 2.0 * h * rate + 1e-6, 0.0, h)
