"""RK4: fourth order, substeps that cover the interval exactly, early stop."""

import math

import pytest

from wip_fmu.model.integrator import integrate, substep_count


def decay(_t, x):
    return (-x[0], x[0] - 2.0 * x[1])


def exact(t):
    return (math.exp(-t), math.exp(-t) - math.exp(-2.0 * t))


def test_fourth_order():
    errors = []
    for max_step in (0.1, 0.05, 0.025):
        _, x, _ = integrate(decay, 0.0, (1.0, 0.0), 1.0, max_step)
        errors.append(max(abs(a - b) for a, b in zip(x, exact(1.0))))
    orders = [math.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert orders == pytest.approx([4.0, 4.0], abs=0.15)


@pytest.mark.parametrize(
    "interval, max_step, count", [(1e-3, 1e-3, 1), (1e-2, 1e-3, 10), (1.1e-3, 1e-3, 2), (1e-4, 1e-3, 1)]
)
def test_substep_count(interval, max_step, count):
    assert substep_count(interval, max_step) == count


def test_stop_condition_ends_at_the_substep():
    t, x, stopped = integrate(lambda _t, x: (1.0,), 0.0, (0.0,), 1.0, 0.1, lambda x: x[0] >= 0.35)
    assert stopped and t == pytest.approx(0.4) and x[0] == pytest.approx(0.4)
