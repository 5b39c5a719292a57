"""The FMI 3.0 FMUs (``build_fmus(fmi=3)``, ``wip-fmu build --fmi 3``): the same models as the
FMI 2.0 ones behind another wrapper, so the same variables, units, start values and dependencies
and the same numbers; valid by fmpy's checks of the FMI 3.0 schema and rules. Their runtime's
refusals and hosts: test_fmi3_runtime.py."""

import math

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from wip_fmu.registry import FMUS


@pytest.fixture(scope="module")
def fmi3(fmus3):
    return fmus3


@pytest.mark.parametrize("name", [spec.name for spec in FMUS])
def test_each_fmi3_fmu_is_valid(fmi3, name):
    assert validate_fmu(str(fmi3[name])) == []
    description = read_model_description(str(fmi3[name]))
    assert description.fmiVersion == "3.0" and description.coSimulation.modelIdentifier == name


def _variables(path):
    description = read_model_description(str(path))
    kinds = {"Float64": "Real"}
    found = {
        v.name: (kinds.get(v.type, v.type), v.causality, v.variability, v.unit, v.start, v.description)
        for v in description.modelVariables
        if v.causality != "independent"
    }
    dependencies = {o.variable.name: sorted(d.name for d in o.dependencies) for o in description.outputs}
    initial = {u.variable.name: sorted(d.name for d in u.dependencies) for u in description.initialUnknowns}
    experiment = description.defaultExperiment
    about = (description.description, description.author, description.license, description.version)
    times = (experiment.startTime, experiment.stopTime, experiment.stepSize, experiment.tolerance)
    return found, dependencies, initial, about, times


@pytest.mark.parametrize("name", [spec.name for spec in FMUS])
def test_the_fmi3_fmus_declare_what_the_fmi2_ones_do(fmi3, fmus, name):
    """Names, types, causalities, variabilities, units, start values, descriptions, output
    dependencies and initial dependencies, the model's description, author, license, version and
    default experiment: all equal (an FMI 3.0 Float64 is an FMI 2.0 Real)."""
    assert _variables(fmi3[name]) == _variables(fmus[name])
    (time,) = [v for v in read_model_description(str(fmi3[name])).modelVariables if v.causality == "independent"]
    assert time.name == "time" and time.unit == "s"  # FMI 3.0 asks for one independent variable


def test_the_fmi3_plant_gives_the_fmi2_plants_numbers(fmi3, fmus):
    """The same model code: fmpy's own master on each plant alone, the same inputs, the same states."""
    inputs = np.array([(0.0, 5.0, -2.0), (0.5, 5.0, -2.0)], dtype=[("time", float), ("u", float), ("tau_ex", float)])
    runs = [
        simulate_fmu(str(path), stop_time=0.5, step_size=1e-3, output_interval=1e-3, input=inputs)
        for path in (fmi3["WipPlant"], fmus["WipPlant"])
    ]
    for name in ("theta_w", "theta_b", "omega_w", "omega_b", "energy"):
        np.testing.assert_array_equal(runs[0][name], runs[1][name])
    assert abs(runs[0]["theta_b"][-1] - runs[0]["theta_b"][0]) > 0.1  # it moved


@pytest.mark.parametrize("name", [spec.name for spec in FMUS])
def test_the_fmi3_bundle_has_its_own_wrapper_only(fmi3, fmus, name):
    """Each version's FMU bundles the models and its own wrapper (the other's imports a package it
    does not carry), under a package name of its own: both kinds can share one process."""
    import importlib.util
    import re
    import zipfile

    bundle = re.compile(r"resources/wipfmu_[0-9a-f]{12}/")  # the models' package, not pythonfmu's

    def files(path):
        with zipfile.ZipFile(path) as archive:
            names = {n.split("/", 2)[2] for n in archive.namelist() if bundle.match(n)}
        sources = {n for n in names if "__pycache__/" not in n}
        # each module compiled beside its source, for a host of the building Python (bytecode.py)
        assert names - sources == {importlib.util.cache_from_source(n) for n in sources}
        return sources

    three, two = files(fmi3[name]), files(fmus[name])
    assert "fmi/fmi3.py" in three and "fmi/fmi2.py" not in three
    assert "fmi/fmi2.py" in two and "fmi/fmi3.py" not in two
    assert three - {"fmi/fmi3.py"} == two - {"fmi/fmi2.py"}  # the same models

    def package(path):
        with zipfile.ZipFile(path) as archive:
            return {n.split("/")[1] for n in archive.namelist() if n.startswith("resources/wipfmu_")}

    assert package(fmi3[name]).isdisjoint(package(fmus[name]))  # pythonfmu's and pythonfmu3's copies too


def test_the_fmi3_plant_offers_model_exchange(fmi3):
    """Its continuous states theta_w, theta_b, omega_w, omega_b, their derivatives (omega_w,
    omega_b, alpha_w, alpha_b: outputs it has anyway), and a host's own solver: fmpy's CVode from
    the FMU's defaults (relative tolerance 1e-8) matches the co-simulation plant over 1 s."""
    description = read_model_description(str(fmi3["WipPlant"]))
    assert description.modelExchange is not None and description.coSimulation is not None
    states = {d.variable.name: d.variable.derivative.name for d in description.derivatives}
    assert states == {"omega_w": "theta_w", "omega_b": "theta_b", "alpha_w": "omega_w", "alpha_b": "omega_b"}
    assert description.defaultExperiment.tolerance == "1e-08"
    start = {"theta_b_0": 0.01}  # the default tilt falls before 1 s
    inputs = np.array([(0.0, 2.0, -1.0), (1.0, 2.0, -1.0)], dtype=[("time", float), ("u", float), ("tau_ex", float)])
    me, cs = (
        simulate_fmu(
            str(fmi3["WipPlant"]),
            fmi_type=kind,
            solver="CVode",
            stop_time=1.0,
            step_size=1e-3,
            output_interval=1e-3,
            start_values=start,
            input=inputs,
        )
        for kind in ("ModelExchange", "CoSimulation")
    )
    assert np.max(np.abs(me["theta_b"] - cs["theta_b"])) < 1e-5
    assert abs(cs["theta_b"][-1] - cs["theta_b"][0]) > 0.01  # it moved


def test_the_fall_is_an_event_of_model_exchange(fmi3):
    """ground_margin = pi/2 - |theta_b| is the plant's event indicator: CVode finds the fall and
    the run ends there, on the ground, within the co-simulation step that the plant discards."""
    description = read_model_description(str(fmi3["WipPlant"]))
    assert [e.variable.name for e in description.eventIndicators] == ["ground_margin"]
    me = simulate_fmu(str(fmi3["WipPlant"]), fmi_type="ModelExchange", solver="CVode", stop_time=2.0)
    fell = me["time"][-1]
    assert 0.5 < fell < 2.0 and abs(abs(me["theta_b"][-1]) - math.pi / 2) < 1e-9
    from wip_fmu.cosim.slave import open_slave

    with open_slave(fmi3["WipPlant"], "plant") as plant:
        plant.setup(0.0, 2.0)
        plant.enter_initialization()
        plant.exit_initialization()
        k, h = 0, 1e-3
        while plant.step(k * h, h):
            k += 1
    assert k * h - 1e-6 < fell <= (k + 1) * h + 1e-6  # the discarded step holds the crossing
