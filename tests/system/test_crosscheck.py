"""wip-fmu crosscheck: the FMUs in the FMI Cross-Check's exporter layout, checked by fmpy's own
validator of a vendor repository and by the cross-check's CSV rules; the plant's reference is its
part of the closed loop."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.cross_check import validate_result
from fmpy.cross_check.validate_vendor_repo import read_csv

from wip_fmu.cli import main
from wip_fmu.interop.crosscheck import STEP, STOP, model_folder, models
from wip_fmu.registry import FMUS


@pytest.fixture(scope="module", params=[2, 3])
def tree(request, tmp_path_factory):
    fmi = request.param
    fmus = request.getfixturevalue("fmus3" if fmi == 3 else "fmus")
    root = tmp_path_factory.mktemp(f"crosscheck{fmi}")
    # its FMUs built for the tree's platform alone: with the three platforms' interpreters they pass 10 MB
    assert main(["crosscheck", "-o", str(root), "--fmi", str(fmi)]) == 0
    return fmi, root, fmus["WipPlant"].parent


def test_fmpys_validator_finds_no_problem(tree):
    fmi, root, _ = tree
    done = subprocess.run(
        [sys.executable, "-m", "fmpy.cross_check.validate_vendor_repo", str(root)], capture_output=True, text=True
    )
    assert "0 problems found" in done.stdout, done.stdout
    count = len(FMUS) + (sum(e.model_exchange for e in FMUS) if fmi == 3 else 0)  # FMI 3.0: the plant under me too
    assert f"Validated {count} FMUs" in done.stdout


@pytest.mark.parametrize("model", models(), ids=[m.name for m in models()])
def test_the_files_keep_the_cross_check_rules(tree, model):
    """Quoted names of the model description, time first and increasing, numbers only, at most
    10 variables and 1 MB a file; the inputs are every input of the FMU."""
    fmi, root, _ = tree
    folder = model_folder(root, fmi, "cs", model.name)
    description = read_model_description(str(folder / f"{model.name}.fmu"))
    names = {v.name for v in description.modelVariables}
    inputs = {v.name for v in description.modelVariables if v.causality == "input"}
    for suffix in ("_in.csv", "_ref.csv"):
        path = folder / f"{model.name}{suffix}"
        header = path.read_text().splitlines()[0].split(",")
        assert all(name.startswith('"') and name.endswith('"') for name in header)
        assert header[0] == '"time"'
        table = read_csv(path, variable_names=names)  # raises on a name the FMU lacks or a time going back
        assert path.stat().st_size <= 1e6 and len(table.dtype.names) <= 11
        assert all(np.all(np.isfinite(table[name])) for name in table.dtype.names)
        assert table["time"][-1] == pytest.approx(STOP)
    assert set(read_csv(folder / f"{model.name}_in.csv").dtype.names[1:]) == inputs
    assert (folder / "README.md").read_text().startswith(f"# {model.name}")


def test_the_plants_reference_is_its_part_of_the_loop(tree):
    """fmpy on the plant alone with the recorded inputs reproduces the loop's plant states: the
    cross-check's comparison passes, and the values agree to rounding."""
    from dataclasses import replace

    from wip_fmu.cosim.master import simulate
    from wip_fmu.locations import shipped
    from wip_fmu.scenario import bind, load

    fmi, root, fmu_dir = tree
    folder = model_folder(root, fmi, "cs", "WipPlant")
    scenario = replace(load(shipped("sweeps") / "comparison_base.toml").with_settings(STEP, STOP, STEP), fmi=fmi)
    setup = bind(scenario, fmu_dir)  # the FMUs the tree copied
    result = simulate(setup.system, setup.settings, setup.sources, setup.events)
    loop = np.zeros(len(result["time"]), dtype=[("time", float), ("theta_b", float), ("omega_b", float)])
    for name in loop.dtype.names:
        loop[name] = result[name if name == "time" else f"plant.{name}"]
    reference = read_csv(folder / "WipPlant_ref.csv")
    assert (
        validate_result(result=loop, reference=reference[["time", "theta_b", "omega_b"]], t_start=0.0, t_stop=STOP)
        is None
    )
    assert np.max(np.abs(reference["theta_b"] - loop["theta_b"])) < 1e-12
