"""The same answer whatever a conforming host's call order: sofirpy, which gets and sets per
connection in the order it is given them, runs the exported paper loop wired in the SSD's order
as close to the continuous reference as libcosim, Ecos and our masters (paper.toml, 1 ms)."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.ssp.ssd import read_ssd

from wip_fmu.cosim.master import simulate
from wip_fmu.export import export_ssp
from wip_fmu.reference import ClosedLoop, paper_disturbance, simulate_reference
from wip_fmu.scenario import bind, load

PAPER = Path(__file__).parents[2] / "scenarios" / "paper.toml"
STOP, STEP = 10.0, 1e-3


@pytest.fixture(scope="module")
def setup(fmus):
    return bind(load(PAPER).with_settings(step=STEP), next(iter(fmus.values())).parent)


@pytest.fixture(scope="module")
def reference():
    times = np.linspace(0.0, STOP, round(STOP / STEP) + 1)
    return simulate_reference(ClosedLoop(), paper_disturbance(), STOP, times)["theta_b"]


def sofirpy_run(setup, package: Path, folder: Path) -> np.ndarray:  # noqa: ANN001
    """sofirpy on the package's FMUs and the scenario's start values, its connections in the SSD's
    order."""
    sofirpy = pytest.importorskip("sofirpy")
    zipfile.ZipFile(package).extractall(folder)
    ssd = read_ssd(str(package))
    components = {c.name: folder / c.source for c in ssd.system.elements}
    connections = ssd.system.connections
    config: dict[str, list[dict[str, str]]] = {}
    for c in connections:
        config.setdefault(c.endElement, []).append(
            {
                "parameter_name": c.endConnector,
                "connect_to_system": c.startElement,
                "connect_to_external_parameter": c.startConnector,
            }
        )
    start = {c.name: dict(c.start_values) for c in setup.system.components if c.start_values}
    result = sofirpy.simulate(
        stop_time=STOP,
        step_size=STEP,
        fmu_paths={name: str(path) for name, path in components.items()},
        connections_config=config,
        start_values=start or None,
        parameters_to_log={"plant": ["theta_b"]},
        logging_step_size=STEP,
    )
    return result["plant.theta_b"].to_numpy()


def test_sofirpy_wired_in_the_ssds_order_is_close_to_the_reference(setup, reference, tmp_path):
    """sofirpy starts without an initial exchange (the plant's u is 0 over the first step)."""
    package = export_ssp(setup, tmp_path / "paper.ssp")
    theta_b = sofirpy_run(setup, package, tmp_path / "x")
    assert len(theta_b) == len(reference)
    assert np.max(np.abs(theta_b - reference)) < 1e-3


def test_our_gauss_seidel_master_keeps_its_accuracy(setup, reference):
    result = simulate(setup.system, setup.settings, setup.sources, setup.events)
    assert np.max(np.abs(result["plant.theta_b"] - reference)) < 2.5e-4  # 2.40e-4 measured
