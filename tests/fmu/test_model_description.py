"""The model descriptions against the standard's rules and the validators."""

import ast
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from wip_fmu.registry import names

NAMES = names()
INTERFACE = {
    "WipPlant": (
        ["u", "tau_ex"],
        ["theta_w", "theta_b", "omega_w", "omega_b", "alpha_w", "alpha_b", "u_applied", "state_time"],
        "m_b m_w I_b I_w l r D_b D_w g theta_w_0 theta_b_0 omega_w_0 omega_b_0".split(),
    ),
    "WipObserver": (
        ["theta_b", "omega_w", "omega_b", "u", "sample_time"],
        ["tau_d1_hat", "tau_d2_hat"],
        "m_b_hat m_w_hat I_b_hat I_w_hat l_hat r_hat g c1 c2 c3 c4 z1_0 z2_0".split(),
    ),
    "WipController": (
        ["theta_b", "omega_b", "tau_d1_hat", "tau_d2_hat"],
        ["u", "s", "w", "v", "e"],
        "m_b_hat m_w_hat I_b_hat I_w_hat l_hat r_hat g c_smc T_f phi gamma d1 d2 theta_b_desired u_max".split(),
    ),
    "WipLqr": (["theta_w", "theta_b", "omega_w", "omega_b"], ["u", "u_demand"], "k1 k2 k3 k4 u_max".split()),
    "WipPid": (["theta_b", "omega_w"], ["u", "u_demand", "e"], "k_p k_i k_d T_d T_t k_w theta_b_desired u_max".split()),
}


@pytest.mark.parametrize("name", NAMES)
def test_fmpy_validate_finds_no_problem(fmus, name):
    assert validate_fmu(str(fmus[name])) == []


@pytest.mark.parametrize("name", NAMES)
def test_fmutool_check_says_compliant(fmus, name):
    fmutool = Path(sys.executable).with_name("fmutool")
    result = subprocess.run([str(fmutool), "-input", str(fmus[name]), "-check"], capture_output=True, text=True)
    output = result.stdout + result.stderr
    assert "seems to be compliant with FMI-2.0" in output and "No semantic error" in output, output


@pytest.mark.parametrize("name", NAMES)
def test_public_interface(fmus, name):
    md = read_model_description(str(fmus[name]))
    by_causality = {}
    for v in md.modelVariables:
        by_causality.setdefault(v.causality, set()).add(v.name)
    inputs, outputs, parameters = INTERFACE[name]
    assert set(inputs) == by_causality["input"]
    assert set(outputs) <= by_causality["output"]
    assert set(parameters) <= by_causality["parameter"]


@pytest.mark.parametrize("name", NAMES)
def test_units_descriptions_variability(fmus, name):
    md = read_model_description(str(fmus[name]))
    defined = {unit.name for unit in md.unitDefinitions}
    for v in md.modelVariables:
        assert v.description, v.name
        if v.type == "Real":
            assert v.unit in defined, v.name
        if v.causality == "parameter":
            assert v.variability in ("fixed", "tunable"), v.name
    assert md.defaultExperiment is not None and float(md.defaultExperiment.stepSize) > 0
    cs = md.coSimulation
    assert cs.canHandleVariableCommunicationStepSize and cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert not cs.canInterpolateInputs


def dependencies(fmus, name):
    md = read_model_description(str(fmus[name]))
    return {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.outputs}


def test_plant_states_depend_on_no_input(fmus):
    deps = dependencies(fmus, "WipPlant")
    for state in ("theta_w", "theta_b", "omega_w", "omega_b"):
        assert deps[state] == []
    assert deps["alpha_b"] == ["tau_ex", "u"]


def test_observer_and_controller_feedthrough(fmus):
    # the step under way ends on the sample at the output's time: its every input feeds through
    assert dependencies(fmus, "WipObserver")["tau_d1_hat"] == ["omega_b", "omega_w", "sample_time", "theta_b", "u"]
    assert dependencies(fmus, "WipController")["u"] == sorted(["theta_b", "omega_b", "tau_d1_hat", "tau_d2_hat"])


@pytest.mark.parametrize("name", NAMES)
def test_bundled_code_imports_only_the_standard_library(fmus, name):
    """And the bundle's own packages: the models' and our copy of pythonfmu, never another's ``pythonfmu``."""
    allowed = set(sys.stdlib_module_names)
    with zipfile.ZipFile(fmus[name]) as archive:
        sources = {n: archive.read(n) for n in archive.namelist() if n.endswith(".py")}
    bundle = {n.split("/")[1] for n in sources if n.count("/") >= 2 and n.split("/")[1].startswith("wipfmu_")}
    assert len(bundle) == 2  # wipfmu_<hash> and wipfmu_pythonfmu_<hash>
    for path, source in sources.items():
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, ast.Import):
                roots = [alias.name.split(".")[0] for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                roots = [node.module.split(".")[0]]
            else:
                continue
            assert set(roots) <= allowed | bundle, (path, roots)
