"""The loop handed to other tools: the disturbance FMU, the SSP package run by libcosim and Ecos,
the container FMU run by fmpy; each against our master on paper.toml at 1 ms for 10 s."""

import subprocess
import sys
import zipfile
from dataclasses import replace
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.ssp.ssd import read_ssd

from wip_fmu.build import build_disturbance_fmu
from wip_fmu.bundle import vendored_name
from wip_fmu.cli import main
from wip_fmu.cosim.master import simulate
from wip_fmu.interop import engines, hosts
from wip_fmu.interop.export import SSD, SSV, export_container, export_ssp
from wip_fmu.model import disturbances as dist
from wip_fmu.scenario import bind, load

pytestmark = pytest.mark.interop

SCENARIOS = Path(__file__).parents[2] / "scenarios"
STATES = ["plant.theta_w", "plant.theta_b", "plant.omega_w", "plant.omega_b"]


@pytest.fixture(scope="module")
def paper(fmus):
    setup = bind(load(SCENARIOS / "paper.toml").with_settings(step=1e-3), next(iter(fmus.values())).parent)
    gauss_seidel = simulate(setup.system, setup.settings, setup.sources, setup.events)
    jacobi = simulate(setup.system, replace(setup.settings, algorithm="jacobi"), setup.sources, setup.events)
    return setup, gauss_seidel, jacobi


@pytest.fixture(scope="module")
def package(paper, tmp_path_factory):
    return export_ssp(paper[0], tmp_path_factory.mktemp("ssp") / "paper.ssp")


def test_the_disturbance_fmu_gives_the_disturbance_at_each_point(tmp_path):
    total = dist.Sum((dist.Sine(10.0, 2.0, 0.3), dist.Pulse(0.4, 0.2, 5.0), dist.Noise(1.0, 3.0, 5)))
    fmu = build_disturbance_fmu(tmp_path, total)
    result = simulate_fmu(str(fmu), stop_time=1.0, step_size=0.01, output_interval=0.01, validate=True)
    np.testing.assert_allclose(result["tau_ex"], [total(t) for t in result["time"]], rtol=1e-12, atol=1e-12)


def test_the_package_is_valid_ssp_and_holds_the_scenario(package, paper):
    setup = paper[0]
    read_ssd(str(package), validate=True)  # fmpy checks SystemStructure.ssd against the SSP 1.0 schema
    with zipfile.ZipFile(package) as archive:
        names = set(archive.namelist())
        root = ElementTree.fromstring(archive.read("SystemStructure.ssd"))
    assert {
        "SystemStructure.ssd",
        "resources/plant.fmu",
        "resources/observer.fmu",
        "resources/controller.fmu",
        "resources/disturbance.fmu",
    } <= names
    bound = {}
    for component in root.iter(f"{{{SSD}}}Component"):
        for parameter in component.iter(f"{{{SSV}}}Parameter"):
            value = parameter[0].get("value")
            bound[(component.get("name"), parameter.get("name"))] = value
    for start in setup.scenario.start_values:
        assert float(bound[(start.component, start.variable)]) == start.value
    wires = {
        (c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
        for c in root.iter(f"{{{SSD}}}Connection")
    }
    assert ("disturbance", "tau_ex", "plant", "tau_ex") in wires and ("controller", "u", "plant", "u") in wires
    experiment = root.find(f"{{{SSD}}}DefaultExperiment")
    assert float(experiment.get("stopTime")) == 10.0


@pytest.mark.parametrize("engine", engines.ENGINES)
def test_the_package_runs_in_another_engine_as_in_our_jacobi_master(engine, package, paper):
    """The engine sets up everything from the package alone (FMUs, parameter bindings, the
    disturbance FMU, connections). Tolerance as in test_engines.py: 1e-6 of each state's range."""
    _, _, jacobi = paper
    theirs = engines.run_ssp(engine, package, 1e-3, 10_000, "paper", STATES)
    for i, column in enumerate(STATES):
        assert np.max(np.abs(theirs[:, i] - jacobi[column][1:])) < 1e-6 * np.ptp(jacobi[column]), column


def test_the_container_fmu_runs_in_fmpy_as_our_jacobi_master(paper, tmp_path):
    """Its FMUs stepped side by side on the values of the last point. fmucontainer initializes the
    embedded FMUs without exchanging values around the loop (it warns so); on paper.toml that
    changes nothing at t = 0 (the controller's start input is the paper's tilt)."""
    setup, _, jacobi = paper
    fmu = export_container(setup, tmp_path / "loop.fmu")
    result = simulate_fmu(
        str(fmu), stop_time=10.0, step_size=1e-3, output_interval=1e-3, validate=True, output=STATES + ["controller.u"]
    )
    assert len(result) == len(jacobi["time"])
    assert result["controller.u"][0] == pytest.approx(jacobi["controller.u"][0], rel=1e-12)
    assert np.max(np.abs(result["plant.theta_b"] - jacobi["plant.theta_b"])) < 1e-6


def test_what_cannot_be_exported_is_one_line_and_exit_2(fmus, tmp_path, capsys):
    fmu_dir = str(next(iter(fmus.values())).parent)
    code = main(["export-ssp", str(SCENARIOS / "saturation.toml"), "-o", str(tmp_path / "s.ssp"), "--fmus", fmu_dir])
    assert code == 2 and "events cannot be exported" in capsys.readouterr().err
    assert not (tmp_path / "s.ssp").exists()
    other = tmp_path / "other.toml"
    other.write_text(
        "[system]\ndisconnect = ['plant.u_applied -> observer.u']\n"
        "[[disturbance]]\nkind = 'step'\ntime = 0.0\nvalue = 1.0\ninput = 'observer.u'\n"
    )
    code = main(["export-container", str(other), "-o", str(tmp_path / "o.fmu"), "--fmus", fmu_dir])
    assert code == 2 and "only a disturbance on plant.tau_ex" in capsys.readouterr().err


@pytest.mark.parametrize("engine", engines.ENGINES)
def test_the_packages_parameter_bindings_are_applied(engine, fmus, tmp_path):
    """heavy_mismatch.toml changes the true plant (120 kg, 1.0 m): a host that ignored the bindings
    would simulate Table 2's rider and miss our master's run by far more than the tolerance."""
    setup = bind(
        load(SCENARIOS / "heavy_mismatch.toml").with_settings(step=1e-3, stop=2.0), next(iter(fmus.values())).parent
    )
    jacobi = simulate(setup.system, replace(setup.settings, algorithm="jacobi"), setup.sources, setup.events)
    package = export_ssp(setup, tmp_path / "heavy.ssp")
    theirs = engines.run_ssp(engine, package, 1e-3, 2_000, "heavy_mismatch", STATES)
    for i, column in enumerate(STATES):
        assert np.max(np.abs(theirs[:, i] - jacobi[column][1:])) < 1e-6 * np.ptp(jacobi[column]), column


def test_the_container_takes_the_scenarios_stop_time(fmus, tmp_path):
    setup = bind(load(SCENARIOS / "paper.toml").with_settings(stop=3.7), next(iter(fmus.values())).parent)
    experiment = read_model_description(str(export_container(setup, tmp_path / "loop.fmu"))).defaultExperiment
    assert (float(experiment.startTime), float(experiment.stopTime)) == (0.0, 3.7)


def test_the_ecos_command_line_runs_the_package_without_python(paper, package, tmp_path):
    """The ``ecos`` program of the ecospy wheel (native, no Python in its process, nothing
    preloaded) gives ecospy's answer on the exported package."""
    setup = replace(paper[0], settings=replace(paper[0].settings, stop=2.0))
    try:
        theta_b = hosts.ecos_cli(package, tmp_path, setup, "paper")
    except engines.EngineError as error:
        pytest.skip(str(error))
    ours = engines.run_ssp("ecos", package, 1e-3, 2_000, "paper", ["plant.theta_b"])[:, 0]
    # the CSV holds six decimals: agreement to its rounding
    assert len(theta_b) == 2_001 and np.max(np.abs(theta_b[1:] - ours)) <= 5.0001e-7


def test_an_fmu_built_after_one_was_loaded_still_carries_pythonfmu(fmus, tmp_path):
    """In a fresh process the scenario's FMUs are loaded (when it is bound) before the disturbance
    FMU is built: that FMU must still hold pythonfmu's Python files (the builder's own copy would
    come from the loaded FMU's folder, removed by then)."""
    fmu_dir = str(next(iter(fmus.values())).parent)
    out = tmp_path / "paper.ssp"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "wip_fmu.cli",
            "export-ssp",
            str(SCENARIOS / "paper.toml"),
            "-o",
            str(out),
            "--fmus",
            fmu_dir,
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    with zipfile.ZipFile(out) as package:
        disturbance = package.read("resources/disturbance.fmu")
    (tmp_path / "disturbance.fmu").write_bytes(disturbance)
    with zipfile.ZipFile(tmp_path / "disturbance.fmu") as fmu:
        assert f"resources/{vendored_name('pythonfmu')}/fmi2slave.py" in fmu.namelist()


def test_libcosim_is_not_run_with_another_parameter_set_than_asked(package):
    """libcosim applies each component's first parameter set whatever it is named: asking for a set
    the package does not hold is refused, not run with other values."""
    with pytest.raises(engines.EngineError, match="not 'other'"):
        engines.run_ssp("libcosim", package, 1e-3, 10, "other", STATES)


def test_export_container_without_the_toolbox_says_what_to_install(fmus, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "fmu_manipulation_toolbox.assembly", None)  # as after a plain install
    paper = Path(__file__).parents[2] / "scenarios" / "paper.toml"
    out = tmp_path / "loop.fmu"
    code = main(["export-container", str(paper), "-o", str(out), "--fmus", str(fmus["WipPlant"].parent)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "extra 'container'" in err[0], err
    assert not out.exists()


@pytest.mark.parametrize("command", ["export-ssp", "export-container", "run"])
def test_an_output_on_a_read_only_file_system_names_it_not_a_temporary_file(tmp_path, command):
    """The output's folder on a read-only mount (a private namespace's tmpfs): exit 2 and one line
    that names the output and the folder, never the temporary file it would have been written to."""
    import shutil

    if shutil.which("unshare") is None:
        pytest.skip("no unshare(1) to mount a read-only file system")
    folder = tmp_path / "ro"
    folder.mkdir()
    output = folder / ("out" if command == "run" else "p.ssp" if command == "export-ssp" else "c.fmu")
    quiet = " -q" if command == "run" else ""
    cli = f"'{sys.executable}' -m wip_fmu.cli {command} paper{quiet} -o '{output}'"
    script = f"mount -t tmpfs -o ro,size=64k none '{folder}' && exec {cli}"
    done = subprocess.run(
        ["unshare", "--mount", "--propagation", "private", "/bin/sh", "-c", script],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    if "mount:" in done.stderr:
        pytest.skip(f"cannot mount here: {done.stderr.strip()}")
    assert done.returncode == 2, done.stderr
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert lines[-1] == f"wip-fmu {command}: {output}: cannot write into {folder}", done.stderr
