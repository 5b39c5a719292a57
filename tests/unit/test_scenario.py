"""Scenario files read and checked without FMUs: the shipped ones load; each mistake is one line
naming the file, the key and the reason."""

import math
from pathlib import Path

import pytest

from wip_fmu.model import disturbances as dist
from wip_fmu.scenario import ScenarioError, load

SCENARIOS = sorted((Path(__file__).parents[2] / "scenarios").glob("*.toml"))


def test_the_shipped_scenarios_are_there():
    names = {path.stem for path in SCENARIOS}
    for wanted in (
        "paper",
        "no_disturbance",
        "large_tilt",
        "rider_push",
        "heavy_mismatch",
        "saturation",
        "cannot_hold",
        "authors_v",
    ):
        assert wanted in names


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_shipped_scenarios_load_and_describe_themselves(path):
    scenario = load(path)
    assert scenario.description and "\n" not in scenario.description
    assert scenario.expectations


def test_paper_scenario_is_section_v():
    scenario = load(Path(__file__).parents[2] / "scenarios" / "paper.toml")
    values = {(s.component, s.variable): s.value for s in scenario.start_values}
    assert values[("plant", "theta_b_0")] == -0.1745
    assert values[("plant", "m_b")] == 78.2 and values[("plant", "D_w")] == 4.0
    for component in ("observer", "controller"):  # [nominal] goes to both
        assert values[(component, "m_b_hat")] == 100.0 and values[(component, "I_b_hat")] == 84.6045
    assert values[("controller", "T_f")] == 0.5 and values[("observer", "c1")] == 2000.0
    (sine,) = scenario.disturbances
    assert sine.gravity_fraction == pytest.approx(1 / 3) and sine.sine["omega"] == 2.0
    assert sine.sine["phase"] == pytest.approx(math.pi / 2)
    assert scenario.settings.stop == 10.0 and scenario.settings.step == 1e-4


def write(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


BAD = [
    ("[simulation]\nstep = -1e-3\n", "simulation.step", "must be > 0"),
    ("[simulation]\nstart = 2.0\nstop = 1.0\n", "simulation.stop", "must be after the start"),
    ("[simulation]\nstop = '10'\n", "simulation.stop", "must be a number, got a string"),
    ("[simulation]\nstep = true\n", "simulation.step", "must be a number, got a boolean"),
    ("[simulation]\nstep = 1e-3\nouput_interval = 1e-2\n", "simulation.ouput_interval", "unknown key"),
    ("[simulation]\nstep = 1e-3\noutput_interval = 1e-4\n", "simulation.output_interval", "must be >= step"),
    ("[simulation]\nalgorithm = 'newton'\n", "simulation.algorithm", "gauss-seidel, jacobi"),
    ("[simulation]\nstop = inf\n", "simulation.stop", "must be finite"),
    ("[simulatoin]\nstop = 1.0\n", "simulatoin", "unknown key"),
    ("[initial]\ntheta_b = 2.0\n", "initial.theta_b", "on the ground"),
    ("[initial]\ntheta = 0.1\n", "initial.theta", "unknown key"),
    ("[[disturbance]]\nvalue = 1.0\n", "disturbance[1].kind", "missing value"),
    ("[[disturbance]]\nkind = 'square'\n", "disturbance[1].kind", "must be one of"),
    ("[[disturbance]]\nkind = 'pulse'\nstart = 1.0\nvalue = 3.0\n", "disturbance[1].duration", "missing value"),
    ("[[disturbance]]\nkind = 'pulse'\nstart = 1.0\nduration = -0.1\nvalue = 3.0\n", "disturbance[1].duration", "> 0"),
    ("[[disturbance]]\nkind = 'step'\ntime = 1.0\nvalue = 3.0\nunit = 'N.m'\n", "disturbance[1].unit", "unknown key"),
    (
        "[[disturbance]]\nkind = 'sine'\namplitude = 1.0\ngravity_fraction = 0.3\nomega = 2.0\n",
        "disturbance[1]",
        "one of amplitude",
    ),
    ("[[disturbance]]\nkind = 'sine'\namplitude = 1.0\n", "disturbance[1]", "one of omega"),
    ("[[disturbance]]\nkind = 'noise'\nstd = 1.0\nbandwidth = 2.0\nseed = 1.5\n", "disturbance[1].seed", "integer"),
    ("[[disturbance]]\nkind = 'ramp'\nstart = 2.0\nslope = 1.0\nend = 1.0\n", "disturbance[1].end", "after start"),
    ("[[disturbance]]\nkind = 'table'\nfile = 'nowhere.csv'\n", "disturbance[1].file", "not found"),
    ("[[disturbance]]\nkind = 'step'\ntime = 1.0\nvalue = 1.0\ninput = 'tau_ex'\n", "disturbance[1].input", "port"),
    ("[disturbance]\nkind = 'step'\n", "disturbance", "array of tables"),
    ("[[event]]\ntime = 1.0\nvalue = 2.0\n", "event[1].set", "missing value"),
    ("[[event]]\ntime = 20.0\nset = 'controller.u_max'\nvalue = 2.0\n", "event[1].time", "must be in the run"),
    ("[[expect]]\nvariable = 'plant.theta_b'\n", "expect[1]", "at least one of max_abs"),
    ("[[expect]]\nfalls = 'no'\n", "expect[1].falls", "true or false"),
    ("[[expect]]\nvariable = 'plant.theta_b'\nmax_abs = 1\nafter = 2\nbefore = 1\n", "expect[1].before", ">= after"),
    (
        "[controller]\nc_smc = [6]\n",
        "controller.c_smc",
        "must be a number, true or false, or a string",
    ),  # its type: at bind
    ("[rover]\nspeed = 1.0\n", "rover", "unknown key"),
    ("[plant]\nm_b = nan\n", "plant.m_b", "must be finite"),
    ("[plant]\nm_b = 1979-05-27\n", "plant.m_b", "must be a number, true or false, or a string"),
    ("[system]\nconnect = ['plant.theta_b controller.theta_b']\n", "system.connect", "not a connection"),
    ("[system.fmus]\ncontroller = 'missing.fmu'\n", "system.fmus.controller", "not found"),
    ("[simulation\nstop = 1.0\n", "", "not valid TOML"),
]


@pytest.mark.parametrize("text, key, reason", BAD, ids=[b[1] + ":" + b[2] for b in BAD])
def test_a_bad_scenario_is_one_line_naming_file_key_and_reason(tmp_path, text, key, reason):
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as error:
        load(path)
    message = str(error.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: {key}")
    assert reason in message


def test_a_missing_file_is_named(tmp_path):
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load(tmp_path / "none.toml")


def test_csv_table_is_read_relative_to_the_scenario(tmp_path):
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "push.csv").write_text("time,a,b\n0,0,1\n1,10,2\n1,20,3\n")
    path = write(tmp_path, "[[disturbance]]\nkind = 'table'\nfile = 'data/push.csv'\ncolumn = 'b'\n")
    (spec,) = load(path).disturbances
    assert spec.component == dist.Table((0.0, 1.0, 1.0), (1.0, 2.0, 3.0))
    (spec,) = load(write(tmp_path, "[[disturbance]]\nkind = 'table'\nfile = 'data/push.csv'\n")).disturbances
    assert spec.component.values == (0.0, 10.0, 20.0)  # the first value column by default


@pytest.mark.parametrize(
    "csv, reason",
    [
        ("time,value\n0,1\n1,x\n", "line 3: not a number"),
        ("time,value\n", "at least one data row"),
        ("time,value\n1,0\n0,1\n", "must not decrease"),
        ("time,value\n0,nan\n", "finite"),
    ],
)
def test_bad_csv_tables_name_the_file_and_line(tmp_path, csv, reason):
    (tmp_path / "t.csv").write_text(csv)
    with pytest.raises(ScenarioError, match=reason) as error:
        load(write(tmp_path, "[[disturbance]]\nkind = 'table'\nfile = 't.csv'\n"))
    assert "disturbance[1].file" in str(error.value) and "t.csv" in str(error.value)


def test_command_line_settings_are_checked(tmp_path):
    scenario = load(write(tmp_path, "[simulation]\nstop = 2.0\nstep = 1e-3\noutput_interval = 1e-2\n"))
    assert scenario.with_settings(step=1e-4, stop=1.0).settings.stop == 1.0
    assert scenario.with_settings(step=1e-1).settings.output_interval is None  # coarser than the interval
    with pytest.raises(ScenarioError, match="--step: must be > 0"):
        scenario.with_settings(step=0.0)
    with pytest.raises(ScenarioError, match="--stop: must be after the start"):
        scenario.with_settings(stop=-1.0)
