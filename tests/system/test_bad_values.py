"""Component values that an FMU refuses are found before anything runs: one line that names the
file, the scenario's key and the FMU's reason, exit 2, nothing written (issue: bad input).

The cases are generated: every value the issue's audit found accepted, in every place a scenario
can give it (its component's table, [nominal], [initial], an event), against the FMUs' own rules.
"""

from __future__ import annotations

import itertools

import pytest

from wip_fmu.cli import main
from wip_fmu.cosim.result import Result
from wip_fmu.cosim.row_store import Table
from wip_fmu.results.analysis import verdicts
from wip_fmu.scenario import Expectation

#: (table, key, values the FMU must refuse): from the audit (m_b = -78.2, l <= 0, ...)
REFUSED = [
    ("plant", "m_b", (-78.2, 0.0)),
    ("plant", "l", (0.0, -0.87)),
    ("plant", "I_b", (0.0,)),
    ("plant", "I_w", (-1.0,)),
    ("plant", "r", (0.0,)),
    ("plant", "D_b", (-0.1,)),
    ("plant", "g", (0.0,)),
    ("plant", "max_step", (0.0, -1e-3)),
    ("controller", "T_f", (0.0, -0.5)),
    ("controller", "phi", (0.0,)),
    ("controller", "d1", (-1.0,)),
    ("controller", "u_max", (-1.0,)),
    ("controller", "c_smc", (0.0,)),
    ("observer", "max_step", (-1e-3, 0.0)),
    ("nominal", "m_b", (0.0, -100.0)),
    ("nominal", "I_w", (0.0,)),
]
CASES = [(table, key, value) for table, key, values in REFUSED for value in values]


def run(tmp_path, text: str, fmu_dir: str, capsys) -> tuple[int, str, object]:
    scenario = tmp_path / "bad.toml"
    scenario.write_text('description = "generated"\n[simulation]\nstop = 0.05\nstep = 1e-3\n' + text)
    out = tmp_path / "out"
    code = main(["run", str(scenario), "-o", str(out), "--fmus", fmu_dir])
    return code, capsys.readouterr().err, out


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return str(next(iter(fmus.values())).parent)


@pytest.mark.parametrize("table, key, value", CASES)
def test_a_refused_start_value_is_one_line_before_anything_runs(tmp_path, fmu_dir, capsys, table, key, value):
    code, err, out = run(tmp_path, f"[{table}]\n{key} = {value!r}\n", fmu_dir, capsys)
    assert code == 2 and not out.exists()
    assert err.count("\n") == 1, err
    assert err.startswith(f"wip-fmu run: {tmp_path / 'bad.toml'}: {table}.{key}: ")
    assert f"= {value!r} refused" in err


@pytest.mark.parametrize(("key", "value"), [("u_max", -1.0), ("u_max", -1e-9)])
def test_a_refused_event_value_is_one_line_before_anything_runs(tmp_path, fmu_dir, capsys, key, value):
    text = f"[[event]]\ntime = 0.02\nset = 'controller.{key}'\nvalue = {value!r}\n"
    code, err, out = run(tmp_path, text, fmu_dir, capsys)
    assert code == 2 and not out.exists() and err.count("\n") == 1, err
    assert err.startswith(f"wip-fmu run: {tmp_path / 'bad.toml'}: event[1].value: ") and f"{key} = " in err


@pytest.mark.parametrize(("c1", "c2", "c3", "c4"), [(0.0, 0.0, 0.0, 0.0), (1.0, 2.0, 2.0, 4.0)])
def test_a_singular_observer_gain_is_one_line_before_anything_runs(tmp_path, fmu_dir, capsys, c1, c2, c3, c4):
    text = f"[observer]\nc1 = {c1}\nc2 = {c2}\nc3 = {c3}\nc4 = {c4}\n"
    code, err, out = run(tmp_path, text, fmu_dir, capsys)
    assert code == 2 and not out.exists() and err.count("\n") == 1, err
    assert err.startswith(f"wip-fmu run: {tmp_path / 'bad.toml'}: observer: ") and "singular" in err


@pytest.mark.parametrize("table, key", sorted({(t, k) for t, k, _ in REFUSED}))
def test_valid_values_in_the_same_places_still_run(tmp_path, fmu_dir, capsys, table, key):
    """The other side of each rule: a value a little inside it runs (here: 1.5 times the default)."""
    from fmpy import read_model_description

    fmu = {"plant": "WipPlant", "controller": "WipController", "observer": "WipObserver", "nominal": "WipObserver"}
    name = f"{key}_hat" if table == "nominal" and key != "g" else key
    md = read_model_description(f"{fmu_dir}/{fmu[table]}.fmu")
    start = float(next(v.start for v in md.modelVariables if v.name == name))
    value = 1.5 * start if start > 0 else 0.5
    code, err, out = run(tmp_path, f"[{table}]\n{key} = {value!r}\n", fmu_dir, capsys)
    assert code in (0, 1) and (out / "results.csv").is_file(), err


@pytest.mark.parametrize(
    "expectation",
    [
        Expectation("expect[0]", falls=True),
        Expectation("expect[0]", falls=False),
        Expectation("expect[0]", variable="x", max_abs=1.0),
    ],
)
def test_a_run_that_ended_in_an_error_passes_no_expectation(expectation):
    from types import SimpleNamespace

    import numpy as np

    result = Result(["time", "x"], np.zeros((1, 2)), "error", "plant: fmi2DoStep returned error", 0.0)
    from wip_fmu.systems import TEMPLATES

    setup = SimpleNamespace(scenario=SimpleNamespace(expectations=(expectation,)), template=TEMPLATES["tsmc"])
    decided = verdicts(setup, result, Table([], []))
    assert decided and not any(v.passed for v in decided) and all("status error" in v.detail for v in decided)


def test_the_cases_cover_every_place():
    assert {t for t, _, _ in REFUSED} == {"plant", "controller", "observer", "nominal"}
    assert len(list(itertools.chain.from_iterable(v for _, _, v in REFUSED))) == len(CASES)


@pytest.mark.parametrize(
    "message, contact, expected",
    [("plant: the body reached the ground", 0.0, False), ("plant: step refused, reworded", 1.0, True)],
)
def test_a_fall_is_the_plants_state_not_its_words(message, contact, expected):
    import numpy as np

    from wip_fmu.results.analysis import fell

    result = Result(
        ["time"], np.zeros((1, 1)), "discarded", message, 0.5, {}, "plant", {"plant.ground_contact": contact}
    )
    from types import SimpleNamespace

    from wip_fmu.systems import TEMPLATES

    assert fell(result, SimpleNamespace(template=TEMPLATES["tsmc"])) is expected


@pytest.mark.parametrize(
    "text, key, words",
    [
        ("[simulation]\nstep = 1e-12\n", "simulation.step", "steps from start to stop; the limit is 1e+08"),
        (
            "[plant]\nmax_step = 1e-12\n",
            "simulation.step",
            "substeps of at most max_step = 1e-12 s; the limit is 1e+06",
        ),
        ("[observer]\nmax_step = 1e-11\n", "simulation.step", "substeps of at most max_step = 1e-11 s"),
    ],
)
def test_what_cannot_finish_is_refused_with_its_numbers(tmp_path, fmu_dir, capsys, text, key, words):
    scenario = tmp_path / "slow.toml"
    scenario.write_text(text)
    code = main(["run", str(scenario), "-o", str(tmp_path / "out"), "--fmus", fmu_dir])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and f": {key}: " in err and words in err, err
    assert not (tmp_path / "out").exists()


def test_an_fmu_refuses_a_step_it_could_not_finish(fmus):
    from wip_fmu.cosim.slave import FmuError, Slave

    with Slave(fmus["WipObserver"], "observer") as slave:
        slave.initialize(0.0)
        with pytest.raises(FmuError, match="communicationStepSize = 1e\\+06 s refused") as error:
            slave.step(0.0, 1e6)
        assert error.value.status == 3
