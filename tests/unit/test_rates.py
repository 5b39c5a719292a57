"""Multi-rate stepping against fake slaves (tests/unit/fake_slave.py), no FMU: a component of a
period of several base steps steps once per period over the whole period (less at the stop), is
exchanged with at the period's end, and holds its outputs in between, under both executors and
both algorithms; the recurrence it must give on x' = -k x with the gain sampled every r steps."""

from __future__ import annotations

import numpy as np
import pytest

from wip_fmu.cosim.algorithms import ALGORITHMS
from wip_fmu.cosim.master import simulate
from wip_fmu.cosim.settings import EXECUTORS, Settings
from wip_fmu.errors import InputError

from .test_algorithms import GAIN, X0, H, loop


def run(fake, algorithm="gauss-seidel", executor="compiled", stop=1.0, rates=(("ctrl", 3 * H),), **options):
    settings = Settings(stop=stop, step=H, algorithm=algorithm, executor=executor, rates=rates, **options)
    result = simulate(fake.system, settings, opener=fake.opener)
    assert result.executor == executor, result.executor_reason
    return result


@pytest.mark.parametrize("executor", EXECUTORS)
def test_a_slow_controller_steps_once_a_period_and_over_it(executor):
    """ctrl at 3 base steps over 1.0 s of 0.1 s: doSteps at 0, 0.3, 0.6, 0.9, of 0.3 s but the last
    (0.1 s: it reaches the stop); the plant at every base step."""
    fake = loop()
    run(fake, executor=executor)
    steps = [(c[0], c[2], c[3]) for c in fake.calls if c[1] == "doStep"]
    ctrl = [value for name, t, h in steps if name == "ctrl" for value in (t, h)]
    assert ctrl == pytest.approx([0.0, 0.3, 0.3, 0.3, 0.6, 0.3, 0.9, 0.1], abs=1e-15)
    assert len([1 for name, _, _ in steps if name == "plant"]) == 10


@pytest.mark.parametrize("executor", EXECUTORS)
def test_gauss_seidel_holds_the_slow_gain_output_over_its_period(executor):
    """u is sampled at 0, 0.3, 0.6, 0.9 and held: x_{k+1} = x_k + H u_k, u_k = -K x_{3 floor(k/3)}."""
    result = run(loop(), executor=executor)
    x = [X0]
    for k in range(10):
        u = -GAIN * x[3 * (k // 3)]
        x.append(x[-1] + H * u)
    np.testing.assert_allclose(result["plant.x"], x, rtol=1e-13)
    u = result["ctrl.u"]
    assert all(u[k] == u[3 * (k // 3)] for k in range(10))  # the held output, row by row


@pytest.mark.parametrize("algorithm", list(ALGORITHMS))
def test_both_executors_give_the_same_bits_at_several_rates(algorithm):
    compiled = run(loop(), algorithm, "compiled", stop=2.05, output_interval=2 * H)
    python = run(loop(), algorithm, "python", stop=2.05, output_interval=2 * H)
    assert compiled.table.columns == python.table.columns
    assert np.array_equal(compiled.data, python.data)


@pytest.mark.parametrize("executor", EXECUTORS)
def test_a_period_of_one_base_step_is_the_single_rate_run(executor):
    single = run(loop(), executor=executor, rates=())
    one = run(loop(), executor=executor, rates=(("ctrl", H),))
    assert np.array_equal(single.data, one.data)


@pytest.mark.parametrize(
    "rates, words",
    [
        ((("ctrl", 2.5 * H),), "rates.ctrl: must be a whole multiple of the step (0.1 s), got 0.25"),
        ((("ctrl", 0.0),), "rates.ctrl: must be a whole multiple"),
        ((("ctrl", -3 * H),), "rates.ctrl: must be a whole multiple"),
        ((("nobody", 3 * H),), "rates.nobody: no component 'nobody' in the system"),
    ],
)
def test_a_rate_that_cannot_be_is_refused_before_anything_runs(rates, words):
    fake = loop()
    with pytest.raises(InputError, match=words.replace("(", r"\(").replace(")", r"\)")):
        run(fake, rates=rates)
    assert not [c for c in fake.calls if c[1] == "instantiate"]
