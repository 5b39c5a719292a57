"""Scenarios bound to the built FMUs: checks against the model descriptions, configuration of the
system, the shipped scenarios' expectations, and the true equivalent disturbance."""

import shutil
from pathlib import Path

import numpy as np
import pytest

from wip_fmu.cosim.master import simulate
from wip_fmu.cosim.system import Port
from wip_fmu.reference import ClosedLoop, paper_disturbance, simulate_reference
from wip_fmu.results import analysis
from wip_fmu.scenario import ScenarioError, bind, load

SCENARIO_DIR = Path(__file__).parents[2] / "scenarios"


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return next(iter(fmus.values())).parent


PAPER_DISTURBANCE = """
[[disturbance]]
kind = "sine"
gravity_fraction = 0.3333333333333333
omega = 2.0
phase = 1.5707963267948966
"""


def scenario_file(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text("[simulation]\nstop = 0.2\nstep = 1e-3\n" + text)
    return path


BAD = [
    ("[[event]]\ntime = 0.1\nset = 'rover.u_max'\nvalue = 1.0\n", "event[1].set", "unknown component 'rover'"),
    ("[controller]\nk_p = 1.0\n", "controller.k_p", "WipController ('controller') has no variable 'k_p'"),
    ("[[event]]\ntime = 0.1\nset = 'controller.c_smc'\nvalue = 1.0\n", "event[1].set", "fixed parameter"),
    (
        "[[event]]\ntime = 0.1\nset = 'controller.u_max'\nvalue = 1.0\nduration = 0.1\n",
        "event[1].duration",
        "only an input",
    ),
    ("[plant]\ntheta_b = 0.1\n", "plant.theta_b", "is an output, not a parameter"),
    ("[controller]\nauthors_v = 1.0\n", "controller.authors_v", "is a Boolean"),
    ("[controller]\nT_f = true\n", "controller.T_f", "is a Real"),
    (
        "[[disturbance]]\nkind = 'step'\ntime = 0.0\nvalue = 1.0\ninput = 'plant.u'\n",
        "disturbance[1].input",
        "already driven",
    ),
    (
        "[[disturbance]]\nkind = 'step'\ntime = 0.0\nvalue = 1.0\ninput = 'plant.theta_b'\n",
        "disturbance[1].input",
        "not an input",
    ),
    ("[[expect]]\nvariable = 'plant.height'\nmax = 1.0\n", "expect[1].variable", "not recorded"),
    ("[system]\ndisconnect = ['plant.theta_b -> plant.u']\n", "system.disconnect", "not one of the default"),
    *(
        (f"[[disturbance]]\nkind = '{kind}'\n{fields}\n", "disturbance[1]", "Nyquist frequency of the 0.001 s step")
        for kind, fields in (
            ("sine", "amplitude = 1.0\nfrequency = 1e308"),
            ("sine", "amplitude = 1.0\nfrequency = 501.0"),
            ("sine", "amplitude = 1.0\nomega = 1e4"),
            ("chirp", "amplitude = 1.0\nf0 = 1.0\nf1 = 2000.0\nstart = 0.0\nduration = 1.0"),
            ("noise", "std = 1.0\nbandwidth = 600.0\nseed = 1"),
        )
    ),
    (
        "[system]\ndisconnect = ['plant.omega_b -> controller.omega_b']\n"
        "connect = ['plant.alpha_b -> controller.omega_b']\n",
        "system",
        "algebraic loop",
    ),
]


@pytest.mark.parametrize("text, key, reason", BAD, ids=[b[1] + ":" + b[2] for b in BAD])
def test_binding_names_the_key_and_the_reason(tmp_path, fmu_dir, text, key, reason):
    path = scenario_file(tmp_path, text)
    with pytest.raises(ScenarioError) as error:
        bind(load(path), fmu_dir)
    message = str(error.value)
    assert "\n" not in message and message.startswith(f"{path}: {key}: ") and reason in message


def test_missing_fmus_say_how_to_build_them(tmp_path):
    with pytest.raises(ScenarioError, match="not found.*wip-fmu build"):
        bind(load(scenario_file(tmp_path, "")), tmp_path / "nowhere")


def run(path, fmu_dir, **settings):
    setup = bind(load(path).with_settings(**settings), fmu_dir)
    return setup, simulate(setup.system, setup.settings, setup.sources, setup.events)


def test_a_swapped_and_an_added_component_come_from_configuration(tmp_path, fmu_dir):
    """A controller FMU from another file, and a second observer with other gains beside the first."""
    mine = tmp_path / "fmus" / "MyController.fmu"
    mine.parent.mkdir()
    shutil.copy(fmu_dir / "WipController.fmu", mine)
    shutil.copy(fmu_dir / "WipObserver.fmu", mine.parent / "SlowObserver.fmu")
    text = (
        """
[system.fmus]
controller = "fmus/MyController.fmu"
slow = "fmus/SlowObserver.fmu"

[system]
connect = ["plant.theta_b -> slow.theta_b", "plant.omega_w -> slow.omega_w", "plant.omega_b -> slow.omega_b",
           "controller.u -> slow.u"]

[slow]
c1 = 200.0
c4 = 200.0
"""
        + PAPER_DISTURBANCE
    )
    setup, result = run(scenario_file(tmp_path, text), fmu_dir, stop=2.0)
    _, plain = run(scenario_file(tmp_path, PAPER_DISTURBANCE, "plain.toml"), fmu_dir, stop=2.0)
    assert result.complete and setup.system.components[2].fmu == mine.resolve()
    np.testing.assert_array_equal(result["plant.theta_b"], plain["plant.theta_b"])  # the slow observer is a spectator
    # the estimate's lag error goes as 1/X (e' = -X M_hat^-1 e + tau_d'): ten times smaller gains, larger errors
    true = analysis.truth_columns(result, setup)["truth.tau_d1"]
    late = result["time"] > 1.0

    def rms(name):
        return np.sqrt(np.mean((result[name][late] - true[late]) ** 2))

    assert rms("slow.tau_d1_hat") > 3 * rms("observer.tau_d1_hat")


def test_true_equivalent_disturbance_is_the_external_torque_when_the_model_is_exact(tmp_path, fmu_dir):
    """Nominal = true and no friction: tau_d = (tau_ex, 0) exactly (eq. (7)), whatever the state."""
    text = """
[plant]
m_b = 100.0
I_b = 84.6045
l = 0.7
D_b = 0.0
D_w = 0.0

[[disturbance]]
kind = "ramp"
start = 0.05
slope = 100.0
"""
    setup, result = run(scenario_file(tmp_path, text), fmu_dir)
    truth = analysis.truth_columns(result, setup)
    np.testing.assert_allclose(truth["truth.tau_d1"], result["plant.tau_ex"], atol=1e-9)
    np.testing.assert_allclose(truth["truth.tau_d2"], 0.0, atol=1e-9)


def test_the_paper_scenario_matches_the_monolithic_reference(fmu_dir):
    """paper.toml through the scenario path, at 1 ms for 2 s: within the issue's 2e-3 rad of the reference."""
    setup, result = run(SCENARIO_DIR / "paper.toml", fmu_dir, step=1e-3, stop=2.0)
    times = result["time"]
    reference = simulate_reference(ClosedLoop(), paper_disturbance(), 2.0, times)
    assert np.max(np.abs(result["plant.theta_b"] - reference["theta_b"])) < 2e-3
    # the recorded disturbance is eq. (32)
    np.testing.assert_allclose(result["plant.tau_ex"], paper_disturbance()(times), rtol=1e-12)
    # and the true equivalent disturbance agrees with the reference's model: tau_d1_hat tracks it to ~1 N.m
    truth = analysis.truth_columns(result, setup)
    late = times > 1.0
    assert np.max(np.abs(truth["truth.tau_d1"][late] - result["observer.tau_d1_hat"][late])) < 1.5


def test_an_input_override_drives_the_plant_for_its_duration(tmp_path, fmu_dir):
    """plant.u held at 0 from 0.1 s for 50 ms: over that window the plant gets u = 0 and the controller's
    u is not applied; after it, the loop has the plant again."""
    text = "[[event]]\ntime = 0.1\nset = 'plant.u'\nvalue = 0.0\nduration = 0.05\n"
    setup, result = run(scenario_file(tmp_path, text), fmu_dir)
    _, plain = run(scenario_file(tmp_path, "", "plain.toml"), fmu_dir)
    t = result["time"]
    before = t <= 0.1 + 1e-9
    np.testing.assert_array_equal(result["plant.theta_b"][before], plain["plant.theta_b"][before])
    u = analysis.input_series(result.table, setup, Port("plant", "u"))
    assert np.all(u[(t >= 0.1 - 1e-9) & (t < 0.15 - 1e-9)] == 0.0)
    np.testing.assert_array_equal(u[t >= 0.15 - 1e-9], result["controller.u"][t >= 0.15 - 1e-9])
    # without torque the body falls faster forward (theta_b more negative) than with it
    assert result["plant.omega_b"][np.searchsorted(t, 0.15)] < plain["plant.omega_b"][np.searchsorted(t, 0.15)]


@pytest.mark.slow
@pytest.mark.parametrize("path", sorted(SCENARIO_DIR.glob("*.toml")), ids=lambda p: p.stem)
def test_each_shipped_scenario_meets_its_expectations(path, fmu_dir):
    setup, result = run(path, fmu_dir)
    verdicts = analysis.verdicts(setup, result, analysis.truth_columns(result, setup))
    assert all(v.passed for v in verdicts), [v for v in verdicts if not v.passed]


def test_an_ill_posed_lqr_design_is_one_line_without_warnings(tmp_path, fmu_dir, capsys):
    path = scenario_file(tmp_path, "[system]\ncontroller = 'lqr'\n[lqr]\nq = [1e300, 1e300, 1.0, 1.0]\n")
    with pytest.raises(ScenarioError, match="lqr: no LQR for these weights"):
        bind(load(path), fmu_dir)
    assert capsys.readouterr().err == ""
