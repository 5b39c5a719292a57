"""Our plant, observer and controller in two co-simulation engines we did not write, libcosim and Ecos, on paper.toml.

Both engines step every FMU from the values at the start of the step (Jacobi), so the fair
comparison is our master with algorithm = "jacobi" at the same step: the same FMUs given the same
inputs give the same numbers up to rounding. Rounding does differ (libcosim counts time in integer
nanoseconds, Ecos adds float steps; 1e-16 differences appear within ten steps), and this
high-gain loop (observer gain 2000, sat(s) with phi = 0.01) amplifies it: measured, up to 1e-8 of
each signal's range after 10 s. The tolerance, 1e-6 of the range, is well above that and far
below the loop's own first-order error at this step (~2e-4 rad at 1 ms, ~1e-3 of theta_b's range).

Ecos reads an output after it has already set the targets' inputs for the next step, so an
output that depends on inputs (controller.u, the estimates) shows the law with the new inputs:
those are compared in libcosim only, whose observer reads before the transfer.
"""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from wip_fmu.cosim.master import simulate
from wip_fmu.interop import engines
from wip_fmu.reference import ClosedLoop, paper_disturbance, simulate_reference
from wip_fmu.scenario import bind, load

pytestmark = pytest.mark.interop

PAPER = Path(__file__).parents[2] / "scenarios" / "paper.toml"


@pytest.fixture(scope="module")
def jacobi(fmus):
    """paper.toml over 10 s at 1 ms, Jacobi, run by our master."""
    setup = bind(load(PAPER).with_settings(step=1e-3), next(iter(fmus.values())).parent)
    setup.settings = replace(setup.settings, algorithm="jacobi")
    return setup, simulate(setup.system, setup.settings, setup.sources, setup.events)


@pytest.mark.parametrize("engine", engines.ENGINES)
def test_engine_matches_our_jacobi_master(engine, jacobi):
    setup, ours = jacobi
    theirs, _ = engines.run(engine, setup)
    assert ours.complete
    np.testing.assert_allclose(theirs["time"], ours["time"][1:], atol=1e-9)
    columns = ["plant.theta_w", "plant.theta_b", "plant.omega_w", "plant.omega_b"]
    if engine == "libcosim":
        columns += ["observer.tau_d1_hat", "observer.tau_d2_hat", "controller.u", "controller.s"]
    for column in columns:
        scale = float(np.ptp(ours[column]))
        assert np.max(np.abs(theirs[column] - ours[column][1:])) < 1e-6 * scale, column


def test_the_jacobi_loop_is_the_papers_loop(jacobi):
    """Independently of any master: the Jacobi run (what libcosim and Ecos do, which the test above
    ties to it) stays within 1e-3 rad of the continuous reference at 1 ms (7.6e-4 measured)."""
    _, ours = jacobi
    assert ours.complete
    reference = simulate_reference(ClosedLoop(), paper_disturbance(), 10.0, ours["time"])
    assert np.max(np.abs(ours["plant.theta_b"] - reference["theta_b"])) < 1e-3


def test_events_are_refused_by_name(fmus, tmp_path):
    scenario = tmp_path / "event.toml"
    scenario.write_text(
        "[simulation]\nstop = 0.1\nstep = 1e-3\n[[event]]\ntime = 0.05\nset = 'controller.u_max'\nvalue = 9.0\n"
    )
    setup = bind(load(scenario), next(iter(fmus.values())).parent)
    with pytest.raises(engines.EngineError, match="events are not carried over"):
        engines.run("ecos", setup)


def test_ecos_runs_the_fmi3_fmus_as_our_jacobi_master_does(fmus3):
    """Ecos (fmi4c, C++: a host with its own FMI 3.0 importer) on the FMI 3.0 FMUs: the plant's
    states equal our Jacobi master's on the same FMUs, within the tolerance above, over 2 s."""
    setup = bind(replace(load(PAPER).with_settings(step=1e-3, stop=2.0), fmi=3), fmus3["WipPlant"].parent)
    setup.settings = replace(setup.settings, algorithm="jacobi")
    ours = simulate(setup.system, setup.settings, setup.sources, setup.events)
    theirs, _ = engines.run("ecos", setup)
    assert ours.complete and len(theirs["time"]) == 2000
    for column in ["plant.theta_w", "plant.theta_b", "plant.omega_w", "plant.omega_b"]:
        scale = float(np.ptp(ours[column]))
        assert np.max(np.abs(theirs[column] - ours[column][1:])) < 1e-6 * scale, column


def test_libcosim_is_not_given_fmi3_fmus(fmus3):
    """libcosim reads FMI 1.0 and 2.0 only, and its process crashes on an FMI 3.0 FMU: refused first."""
    setup = bind(replace(load(PAPER).with_settings(step=1e-3, stop=0.1), fmi=3), fmus3["WipPlant"].parent)
    with pytest.raises(engines.EngineError, match="libcosim: plant, observer, controller: an FMI 3.0 FMU"):
        engines.run("libcosim", setup)
