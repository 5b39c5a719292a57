"""System templates: a new loop is a registered template, with no change to the scenario code; a
run reads each FMU's model description once."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from wip_fmu.cosim import descriptions, unpacked
from wip_fmu.runs import execute
from wip_fmu.scenario import ScenarioError, bind, load
from wip_fmu.systems import TEMPLATES, KeyTable, owner_of, register
from wip_fmu.systems.paper import INITIAL, LQR, NOMINAL

SCENARIO = """
[simulation]
stop = 1.0
step = 1e-3

[system]
controller = "{controller}"

[initial]
theta_b = 0.05

[nominal]
m_b = 75.0

[[disturbance]]
kind = "step"
time = 0.3
value = 20.0
"""


@pytest.fixture
def plant_and_lqr():
    """The LQR loop without the observer (which it runs unused), as a template of its own."""
    connections = tuple(c for c in LQR.connections if "observer" not in c)
    fmus = {name: file for name, file in LQR.fmus.items() if name != "observer"}
    nominal = KeyTable("nominal", ("controller",), NOMINAL.parameters)  # the LQR's design takes them
    template = register(
        replace(
            LQR,
            name="lqr_alone",
            description="plant and LQR",
            fmus=fmus,
            connections=connections,
            key_tables=(INITIAL, nominal),
        )
    )
    yield template
    del TEMPLATES[template.name]


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return next(iter(fmus.values())).parent


def test_a_registered_template_runs_from_a_scenario_with_no_other_change(plant_and_lqr, fmu_dir, tmp_path):
    runs = {}
    for controller in ("lqr", plant_and_lqr.name):
        path = tmp_path / f"{controller}.toml"
        path.write_text(SCENARIO.format(controller=controller))
        setup = bind(load(path), fmu_dir)
        runs[controller] = execute(setup)
    alone, full = runs[plant_and_lqr.name], runs["lqr"]
    assert sorted(c.name for c in alone.setup.system.components) == ["controller", "plant"]
    assert alone.result.complete and not any(c.startswith("observer.") for c in alone.result.columns)
    # the observer's outputs go nowhere in the LQR loop: the plant moves the same, to the bit
    for column in ("plant.theta_b", "plant.omega_w", "controller.u"):
        np.testing.assert_array_equal(alone.result[column], full.result[column])
    # and the design table, the key tables and the disturbance went where the template says
    assert alone.setup.parameters("plant")["theta_b_0"] == 0.05
    assert alone.setup.parameters("controller")["k1"] == full.setup.parameters("controller")["k1"]


def test_a_table_of_another_template_names_its_owner(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[system]\ncontroller = "tsmc"\n[lqr]\nr = 0.1\n')
    assert owner_of("lqr") is LQR
    with pytest.raises(ScenarioError, match=r'lqr: a table of \[system\] controller = "lqr", not of "tsmc"'):
        load(path)


def test_an_unknown_template_lists_the_registered_ones(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[system]\ncontroller = "mpc"\n')
    with pytest.raises(ScenarioError, match="system.controller") as error:
        load(path)
    assert all(name in str(error.value) for name in TEMPLATES)


def test_a_run_reads_each_model_description_once(fmu_dir, monkeypatch):
    looked: list[str] = []
    real = unpacked.parsed_description
    monkeypatch.setattr(unpacked, "parsed_description", lambda path: looked.append(Path(path).name) or real(path))
    descriptions._parsed.cache_clear()
    paper = load(Path(__file__).parents[2] / "scenarios" / "paper.toml").with_settings(step=1e-3, stop=0.05)
    run = execute(bind(paper, fmu_dir))
    assert run.result.complete
    # each made once in the process: loaded as the cache keeps it, or read from its XML (then kept)
    assert sorted(looked) == ["WipController.fmu", "WipObserver.fmu", "WipPlant.fmu"]
    assert descriptions._parsed.cache_info().misses == 3
