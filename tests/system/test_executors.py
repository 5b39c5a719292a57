"""The compiled executor against the Python reference on the real FMUs: every shipped scenario
(its disturbances, events, overrides and falls), both algorithms, FMI 2.0 and FMI 3.0, recorded
bit for bit the same, ended the same way."""

from dataclasses import replace

import numpy as np
import pytest

from wip_fmu.cosim.algorithms import ALGORITHMS
from wip_fmu.cosim.master import simulate
from wip_fmu.scenario import bind, load

from .golden import SCENARIOS

LQR = "lqr_rough_road"  # the LQR system on the roughest road: the other template


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("algorithm", list(ALGORITHMS))
@pytest.mark.parametrize("scenario", [*SCENARIOS, LQR], ids=lambda p: getattr(p, "stem", p))
def test_both_executors_give_the_same_bits(scenario, algorithm, fmi, fmus, fmus3, tmp_path):
    if scenario == LQR:
        rough = next(s for s in SCENARIOS if s.stem == "rough_road")
        scenario = tmp_path / f"{LQR}.toml"
        text = rough.read_text().replace("[simulation]", '[system]\ncontroller = "lqr"\n\n[simulation]', 1)
        scenario.write_text(text.replace('"data/', f'"{rough.parent}/data/'))
    folder = next(iter((fmus if fmi == 2 else fmus3).values())).parent
    setup = bind(replace(load(scenario), fmi=fmi), folder)
    # at 1 ms at most (the paper's 0.1 ms runs are the golden test's), every step recorded
    settings = replace(setup.settings.with_step(max(setup.settings.step, 1e-3)), algorithm=algorithm)
    results = {}
    for executor in ("python", "compiled"):
        result = simulate(setup.system, replace(settings, executor=executor), setup.sources, setup.events)
        assert result.executor == executor, result.executor_reason
        results[executor] = result
    a, b = results["python"], results["compiled"]
    assert (a.status, a.message, a.stop_time, a.stopped_by, a.final) == (
        b.status, b.message, b.stop_time, b.stopped_by, b.final
    )  # fmt: skip
    assert a.columns == b.columns and a.data.shape == b.data.shape
    assert np.array_equal(a.data.view(np.uint64), b.data.view(np.uint64))
