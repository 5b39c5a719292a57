"""The same closed loop whatever a host's call order: the paper's loop at 1 ms over 2 s in our
master (Gauss-Seidel, Jacobi), in a host of our own that steps the FMUs in each of the 6 orders
and in a random order at every step, in pathsim (its blocks in the 6 orders), in sofirpy (its
connections in the 6 orders of their targets), in cofmupy (no initial exchange: its connected
inputs start at 0) and in mosaik with mosaik-fmi on FMI++ (the controller's u time-shifted). Each
run completes and stays within 2e-3 rad of the continuous reference (our Gauss-Seidel within
3e-4): a host's order costs at most what a one-step delay costs."""

from __future__ import annotations

import itertools
import math
import subprocess
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from wip_fmu.cosim.master import simulate
from wip_fmu.interop import hosts
from wip_fmu.interop.engines import EngineError
from wip_fmu.interop.export import export_ssp
from wip_fmu.reference import ClosedLoop, paper_disturbance, simulate_reference
from wip_fmu.registry import BY_NAME, names
from wip_fmu.scenario import bind, load

from . import order_host

pytestmark = pytest.mark.interop

ROOT = Path(__file__).parents[2]
PAPER = ROOT / "scenarios" / "paper.toml"
STOP, STEP = 2.0, 1e-3
STEPS = round(STOP / STEP)
BOUND = 2e-3  # rad: what any order may cost
LOOP = ("plant", "observer", "controller")
ORDERS = [",".join(order) for order in itertools.permutations(LOOP)]
SEEDS = range(5)


@pytest.fixture(scope="module")
def setup(fmus):
    return bind(load(PAPER).with_settings(step=STEP, stop=STOP), next(iter(fmus.values())).parent)


@pytest.fixture(scope="module")
def reference() -> np.ndarray:
    """theta_b of the continuous closed loop at every communication point, from t = 0."""
    return simulate_reference(ClosedLoop(), paper_disturbance(), STOP, np.arange(STEPS + 1) * STEP)["theta_b"]


@pytest.fixture(scope="module")
def package(setup, tmp_path_factory) -> Path:
    return export_ssp(setup, tmp_path_factory.mktemp("ssp") / "paper.ssp")


def error(theta_b: np.ndarray, reference: np.ndarray, first: int = 0) -> float:
    """max |theta_b - reference|, ``theta_b`` starting at communication point ``first``; the run must be whole."""
    assert len(theta_b) == len(reference) - first, f"the run ended after {len(theta_b)} points"
    return float(np.max(np.abs(theta_b - reference[first:])))


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_our_master(setup, reference, algorithm):
    result = simulate(setup.system, replace(setup.settings, algorithm=algorithm), setup.sources, setup.events)
    assert result.complete, result.message
    measured = error(np.asarray(result["plant.theta_b"]), reference)
    assert measured <= (3e-4 if algorithm == "gauss-seidel" else BOUND), measured


@pytest.mark.parametrize("order", ORDERS)
def test_a_host_that_steps_in_a_fixed_order(setup, reference, order):
    """Each FMU's inputs set from the outputs as they are just before its doStep, also in
    initialization (a host that exchanges nothing there is the pathsim case below)."""
    assert error(order_host.run(setup, order.split(",")), reference) <= BOUND


@pytest.mark.parametrize("seed", SEEDS)
def test_a_host_that_steps_in_a_random_order_at_every_step(setup, reference, seed):
    """The plant's sample may reach the observer one step late at one step and at once at the
    next: the observer integrates over the plant's time between samples (state_time)."""
    assert error(order_host.run(setup, None, seed=seed), reference) <= BOUND


@pytest.mark.parametrize("order", ORDERS)
def test_pathsim_with_its_blocks_in_each_order(setup, package, reference, tmp_path, order):
    """pathsim steps its co-simulation blocks in list order at each of their events, each block
    initialized alone (its inputs at their start values), the disturbance FMU last."""
    try:
        theta_b = hosts.pathsim(package, tmp_path, setup, [*order.split(","), "disturbance"])
    except EngineError as missing:
        pytest.skip(str(missing))
    assert error(theta_b, reference, first=1) <= BOUND  # the values after each step from t = 0


@pytest.mark.parametrize("order", ORDERS)
def test_sofirpy_with_its_connections_in_each_order(setup, package, reference, tmp_path, order):
    """sofirpy gets and sets per connection in the order it is given them, grouped by target:
    the targets in each of the 6 orders. It makes no initial exchange."""
    try:
        theta_b = hosts.sofirpy(package, tmp_path, setup, order.split(","))
    except EngineError as missing:
        pytest.skip(str(missing))
    assert error(theta_b, reference) <= BOUND


def test_cofmupy_without_initial_values(setup, package, reference, tmp_path):
    """cofmupy's configuration holds the parameter values and nothing for the connected inputs,
    which it starts at 0; it steps the loop as one group, Jacobi. Its results are the values after
    each step."""
    if hosts.cofmupy_python(ROOT) is None:
        pytest.skip(
            "no venv with cofmupy: python3 -m venv .venv-cofmupy && .venv-cofmupy/bin/pip install cofmupy==1.0.0"
        )
    assert error(hosts.cofmupy(package, tmp_path, setup), reference, first=1) <= BOUND


def test_mosaik_with_mosaik_fmi_runs_the_loop_to_the_end(setup, package, reference, tmp_path):
    """mosaik steps the four FMUs through FMI++, the controller's u time-shifted (its cycle's one
    way through), and ends every run by freeing each instance and then calling fmi2Terminate on it
    (FMI++'s destructor): the whole run, within the bound, and the process ends with status 0."""
    if hosts.mosaik_python(ROOT) is None:
        pytest.skip(hosts.MOSAIK_VENV)
    assert error(hosts.mosaik(package, tmp_path, setup), reference, first=1) <= BOUND


@pytest.mark.parametrize("name", names())
def test_fmipp_frees_then_terminates_and_the_host_lives(fmus, tmp_path, name):
    """FMI++ alone, as mosaik-fmi drives it: terminate() frees the instance, the object's
    deletion calls fmi2Terminate on it; the runtime refuses that call and the host ends with 0."""
    python = hosts.mosaik_python(ROOT)
    if python is None:
        pytest.skip(hosts.MOSAIK_VENV)
    output = BY_NAME[name].numeric_outputs()[0]
    command = [str(python), str(hosts.MOSAIK_RUNNER), "alone", str(fmus[name]), str(tmp_path), name, output, "20"]
    done = subprocess.run([*command, "1e-3"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, (done.returncode, done.stderr[-2000:])
    assert math.isfinite(float(done.stdout.split()[-1]))
