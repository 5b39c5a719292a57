"""RK4: fourth order, substeps that cover the interval exactly, early stop."""

import math

import pytest

from wip_fmu.model.integrator import integrate, rk4_step, rk4_step_2, rk4_step_mechanical, substep_count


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


def test_written_out_forms_are_the_classical_step():
    """rk4_step_2 and rk4_step_mechanical are rk4_step with the tuples unrolled: equal to rounding."""

    def f2(t, x1, x2):
        return (math.sin(t) * x2 - x1, x1 * x2 + 0.3)

    x = (0.4, -1.1)
    assert rk4_step_2(f2, 0.2, x, 0.05) == pytest.approx(rk4_step(lambda t, y: f2(t, *y), 0.2, x, 0.05), rel=1e-14)

    def accel(q2, v1, v2):
        return (-math.sin(q2) * v1, -9.0 * math.sin(q2) - 0.1 * v2 + v1 * v1)

    state = (0.3, 0.7, -0.2, 1.5)
    expected = rk4_step(lambda t, y: (y[2], y[3], *accel(y[1], y[2], y[3])), 0.0, state, 0.01)
    assert rk4_step_mechanical(accel, 0.0, state, 0.01) == pytest.approx(expected, rel=1e-14)
