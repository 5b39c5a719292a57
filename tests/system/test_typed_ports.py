"""Ports of every FMI 2.0 type beside the paper's loop (issue: all variable types): Integer,
Boolean, Enumeration and String outputs recorded, connected between FMUs of our own (pythonfmu
slaves built here), set by events and overrides, and refused with one clear error when the
types do not match."""

import json
import math
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from wip_fmu.build import finish_fmu
from wip_fmu.cli import main
from wip_fmu.cosim.master import simulate
from wip_fmu.native import compile_runtime
from wip_fmu.scenario import ScenarioError, bind, load

HERE = Path(__file__).parent / "typed"
STEP = 1e-3
#: Stair.mode and Sink.mode become Enumerations of this type (pythonfmu 0.7.0 writes no Enumeration)
MODES = {"idle": 1, "run": 2, "stop": 3}


def enumerated(xml: str, variable: str, type_name: str, items: dict[str, int]) -> str:
    """``xml`` with the Integer ``variable`` made an Enumeration of a type with ``items``."""
    definition = "".join(f'<Item name="{name}" value="{value}"/>' for name, value in items.items())
    simple = f'<SimpleType name="{type_name}"><Enumeration>{definition}</Enumeration></SimpleType>'
    types = f"<TypeDefinitions>{simple}</TypeDefinitions>"
    xml = re.sub(r"(\s*<(LogCategories|DefaultExperiment|ModelVariables)\b)", types + r"\1", xml, count=1)
    pattern = rf'(<ScalarVariable name="{variable}"[^>]*>\s*)<Integer\b'
    xml, count = re.subn(pattern, rf'\1<Enumeration declaredType="{type_name}"', xml)
    assert count == 1
    return xml


def build_slave(script: Path, dest: Path, items: dict[str, int] | None = None) -> Path:
    """A pythonfmu slave finished as our FMUs are (wip-fmu's runtime as its binary), its mode an Enumeration."""
    from pythonfmu.builder import FmuBuilder

    identifier = script.stem.capitalize()
    draft = dest / f"{identifier}.draft.fmu"
    FmuBuilder.build_FMU(script, dest=draft)
    with zipfile.ZipFile(draft) as archive:
        entries = {name: archive.read(name) for name in archive.namelist()}
    xml = enumerated(entries["modelDescription.xml"].decode(), "mode", "Mode", items or MODES)
    entries["modelDescription.xml"] = xml.encode()
    with zipfile.ZipFile(draft, "w") as archive:
        for name, data in entries.items():
            archive.writestr(name, data)
    target = dest / f"{identifier}.fmu"
    finish_fmu(draft, target, identifier, compile_runtime())
    draft.unlink()
    return target


@pytest.fixture(scope="module")
def typed(tmp_path_factory):
    dest = tmp_path_factory.mktemp("typed")
    return {"stair": build_slave(HERE / "stair.py", dest), "sink": build_slave(HERE / "sink.py", dest)}


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return next(iter(fmus.values())).parent


def scenario(tmp_path, typed, text, connect=None):
    connections = connect or [
        "plant.theta_b -> stair.theta_b",
        "stair.count -> sink.n",
        "stair.tilted -> sink.flag",
        "stair.label -> sink.text",
        "stair.mode -> sink.mode",
    ]
    path = tmp_path / "typed.toml"
    path.write_text(
        f"[simulation]\nstop = 0.6\nstep = {STEP}\n\n[initial]\ntheta_b = -0.1745\n\n"
        f'[system.fmus]\nstair = "{typed["stair"]}"\nsink = "{typed["sink"]}"\n\n'
        f"[system]\nconnect = {json.dumps(connections)}\n\n{text}"
    )
    return path


def test_our_typed_fmus_are_valid(typed):
    for fmu in typed.values():
        assert validate_fmu(str(fmu)) == []


def test_every_type_is_recorded_and_carried_between_fmus(tmp_path, typed, fmu_dir):
    setup = bind(load(scenario(tmp_path, typed, "[stair]\ngain = 2\n")), fmu_dir)
    result = simulate(setup.system, setup.settings, setup.sources, setup.events)
    assert result.complete, result.message
    t = result["time"]
    steps = np.round(t / STEP)
    # Integer: 2 per step; Boolean as 0/1; Enumeration by its value; carried to the sink at the same point
    np.testing.assert_array_equal(result["stair.count"], 2 * steps)
    np.testing.assert_array_equal(result["stair.tilted"], (result["plant.theta_b"] < 0).astype(float))
    np.testing.assert_array_equal(result["stair.mode"], 1 + steps % 3)
    np.testing.assert_array_equal(result["sink.twice"], 2 * result["stair.count"])
    np.testing.assert_array_equal(result["sink.negated"], 1 - result["stair.tilted"])
    np.testing.assert_array_equal(result["sink.mode_value"], result["stair.mode"])
    assert set(np.unique(result["stair.tilted"])) == {0.0, 1.0}  # the body crosses upright
    # String: not a column; its changes in result.strings, and its length carried to the sink
    assert "stair.label" not in result.columns
    assert result.strings["stair.label"] == [(0.0, "even")]  # 2 x steps is even throughout
    np.testing.assert_array_equal(result["sink.length"], 4.0)
    # the paper's loop beside them is untouched
    plain = bind(load(scenario(tmp_path, typed, "", connect=["plant.theta_b -> stair.theta_b"])), fmu_dir)
    alone = simulate(plain.system, plain.settings, plain.sources, plain.events)
    np.testing.assert_array_equal(result["plant.theta_b"], alone["plant.theta_b"])


def test_events_set_integer_boolean_enumeration_and_string_values(tmp_path, typed, fmu_dir):
    text = """
[[event]]
time = 0.1
set = "stair.gain"      # a tunable Integer parameter
value = 3

[[event]]
time = 0.2
set = "stair.offset"    # an Integer input nothing drives
value = 1

[[event]]
time = 0.3
set = "stair.reset"     # a Boolean input nothing drives
value = true
duration = 0.05

[[event]]
time = 0.4
set = "sink.n"          # a connected Integer input, overridden for a while
value = 7
duration = 0.1

[[event]]
time = 0.45
set = "sink.mode"       # an Enumeration by its item's name
value = "stop"
duration = 0.05

[[event]]
time = 0.5
set = "sink.text"       # a String input, overridden
value = "hello, unicycle"
"""
    setup = bind(load(scenario(tmp_path, typed, text)), fmu_dir)
    result = simulate(setup.system, setup.settings, setup.sources, setup.events)
    assert result.complete, result.message
    t, count = result["time"], result["stair.count"]
    k = np.round(t / STEP).astype(int)  # the point after k steps; an event at k acts from point k + 1 on
    steps = np.where(k <= 300, k, np.where(k <= 350, 0, k - 350))  # reset held over steps 301..350
    gain = np.where(k <= 100, 1, 3)
    offset = np.where(k <= 200, 0, 1)
    np.testing.assert_array_equal(count, offset + gain * steps)
    np.testing.assert_array_equal(result["stair.mode"], 1 + steps % 3)
    # the override holds sink.n at 7 over points 401..500, then the connection drives it again
    held = (k > 400) & (k <= 500)
    np.testing.assert_array_equal(result["sink.twice"], np.where(held, 14, 2 * count))
    stopped = (k > 450) & (k <= 500)
    np.testing.assert_array_equal(result["sink.mode_value"], np.where(stopped, MODES["stop"], result["stair.mode"]))
    # the label ("odd", "even") is carried as a String until the override reaches the sink: its length
    label = np.where(count % 2 == 1, len("odd"), len("even"))
    np.testing.assert_array_equal(result["sink.length"], np.where(k > 500, len("hello, unicycle"), label))
    # the label's changes, at the points the count's parity changed
    changes = result.strings["stair.label"]
    parity = ["odd" if c % 2 else "even" for c in count]
    expected = [(t[i], parity[i]) for i in range(len(t)) if i == 0 or parity[i] != parity[i - 1]]
    assert changes == expected and len(changes) > 2


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        (
            '[[event]]\ntime = 0.1\nset = "stair.gain"\nvalue = 2.5',
            r"event\[1\]\.value: stair\.gain is an Integer, got 2\.5",
        ),
        (
            '[[event]]\ntime = 0.1\nset = "stair.reset"\nvalue = 1',
            r"stair\.reset is a Boolean, got 1.0 \(write true or false\)",
        ),
        (
            '[[event]]\ntime = 0.1\nset = "sink.mode"\nvalue = "fast"',
            r"is an Enumeration of idle = 1, run = 2, stop = 3, got 'fast'",
        ),
        (
            '[[event]]\ntime = 0.1\nset = "sink.mode"\nvalue = 4',
            r"is an Enumeration of idle = 1, run = 2, stop = 3, got 4",
        ),
        ('[[event]]\ntime = 0.1\nset = "stair.offset"\nvalue = 3e9', r"is an Integer \(a C int\), got 3000000000"),
        ('[[event]]\ntime = 0.1\nset = "sink.text"\nvalue = 3', r"sink\.text is a String, got 3\.0"),
        ("[stair]\ngain = true", r"stair\.gain: stair\.gain is an Integer, got True"),
        ('[plant]\nm_b = "heavy"', r"plant\.m_b: plant\.m_b is a Real, got 'heavy'"),
        (
            '[[disturbance]]\ninput = "stair.offset"\nkind = "step"\nvalue = 1.0\ntime = 0.1',
            r"disturbance\[1\]\.input: stair\.offset is an Integer input; a function of time drives a Real input",
        ),
        (
            '[[expect]]\nvariable = "stair.label"\nmax = 1.0',
            r"expect\[1\]\.variable: 'stair\.label' is a String output",
        ),
    ],
)
def test_a_value_of_the_wrong_type_is_one_clear_error(tmp_path, typed, fmu_dir, text, reason):
    with pytest.raises(ScenarioError, match=reason):
        bind(load(scenario(tmp_path, typed, text)), fmu_dir)


@pytest.mark.parametrize(
    ("connection", "reason"),
    [
        (
            "stair.count -> sink.flag",
            "stair.count is an Integer output, sink.flag a Boolean input; connect ports of one type",
        ),
        ("stair.count -> plant.tau_ex", "stair.count is an Integer output, plant.tau_ex a Real input"),
        ("stair.label -> sink.n", "stair.label is a String output, sink.n an Integer input"),
    ],
)
def test_a_connection_between_types_is_refused_at_bind(tmp_path, typed, fmu_dir, connection, reason, capsys):
    path = scenario(tmp_path, typed, "", connect=["plant.theta_b -> stair.theta_b", connection])
    with pytest.raises(ScenarioError, match=re.escape(reason)):
        bind(load(path), fmu_dir)
    # and on the command line: one line, exit 2, nothing run
    assert main(["run", str(path), "--fmus", str(fmu_dir), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and reason in err and not (tmp_path / "out").exists()


def test_an_enumeration_connects_only_to_one_that_has_its_values(tmp_path, fmu_dir):
    dest = tmp_path / "fmus"
    dest.mkdir()
    typed = {
        "stair": build_slave(HERE / "stair.py", dest),
        "sink": build_slave(HERE / "sink.py", dest, {"idle": 1, "run": 2}),
    }
    with pytest.raises(
        ScenarioError, match=re.escape("stair.mode (Mode) can take 3, which sink.mode (Mode) does not have")
    ):
        bind(load(scenario(tmp_path, typed, "")), fmu_dir)


def test_results_csv_and_summary_hold_every_type(tmp_path, typed, fmu_dir):
    out = tmp_path / "out"
    text = '[[event]]\ntime = 0.2\nset = "stair.offset"\nvalue = 1\n'
    assert main(["run", str(scenario(tmp_path, typed, text)), "--fmus", str(fmu_dir), "-o", str(out)]) == 0
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    assert {"stair.count", "stair.tilted", "stair.mode", "sink.twice", "sink.negated"} <= set(header)
    assert "stair.label" not in header
    summary = json.loads((out / "summary.json").read_text())
    changes = summary["strings"]["stair.label"]
    assert changes[0] == [0.0, "even"] and changes[1][1] == "odd" and math.isclose(changes[1][0], 0.001)
    assert summary["fmus"]["stair"]["parameters"]["gain"] == 1


def test_the_ssp_export_types_every_connector_and_parameter(tmp_path, typed, fmu_dir):
    """Each connector and parameter of the SSD has its variable's type (SSP 1.0): an Enumeration
    names its type, which the SSD defines with the FMU's items; a parameter value is of its type."""
    from xml.etree import ElementTree

    from fmpy import read_model_description

    from wip_fmu.interop.export import SSC, SSD, SSV

    package = tmp_path / "typed.ssp"
    path = scenario(tmp_path, typed, '[stair]\ngain = 2\n\n[sink]\ntext = "start"\n')
    assert main(["export-ssp", str(path), "--fmus", str(fmu_dir), "-o", str(package)]) == 0
    with zipfile.ZipFile(package) as archive:
        root = ElementTree.fromstring(archive.read("SystemStructure.ssd"))
    assert [child.tag.split("}")[1] for child in root] == ["System", "Enumerations", "DefaultExperiment"]
    (mode,) = root.find(f"{{{SSD}}}Enumerations")
    assert mode.get("name") == "Mode" and {i.get("name"): int(i.get("value")) for i in mode} == MODES
    types = {}
    for name, fmu in typed.items():
        types[name] = {v.name: v.type for v in read_model_description(str(fmu)).modelVariables}
    checked = 0
    for component in root.iter(f"{{{SSD}}}Component"):
        if component.get("name") not in typed:
            continue
        for connector in component.iter(f"{{{SSD}}}Connector"):
            (kind,) = connector
            assert kind.tag == f"{{{SSC}}}{types[component.get('name')][connector.get('name')]}"
            if kind.tag.endswith("Enumeration"):
                assert kind.get("name") == "Mode"
            checked += 1
    assert checked == 15  # stair: 3 inputs, 4 outputs; sink: 4 inputs, 4 outputs
    parameters = {p.get("name"): p[0] for p in root.iter(f"{{{SSV}}}Parameter")}
    assert parameters["gain"].tag == f"{{{SSV}}}Integer" and parameters["gain"].get("value") == "2"
    assert parameters["text"].tag == f"{{{SSV}}}String" and parameters["text"].get("value") == "start"


def test_jacobi_carries_every_type_from_the_last_point(tmp_path, typed, fmu_dir):
    """Jacobi sets every input from the outputs read at the last point: the sink answers one step late."""
    path = scenario(tmp_path, typed, "[stair]\ngain = 3\n")
    path.write_text(path.read_text().replace("[simulation]\n", '[simulation]\nalgorithm = "jacobi"\n'))
    setup = bind(load(path), fmu_dir)
    result = simulate(setup.system, setup.settings, setup.sources, setup.events)
    assert result.complete, result.message
    count, tilted = result["stair.count"], result["stair.tilted"]
    np.testing.assert_array_equal(count, 3 * np.round(result["time"] / STEP))
    np.testing.assert_array_equal(result["sink.twice"][1:], 2 * count[:-1])
    np.testing.assert_array_equal(result["sink.negated"][1:], 1 - tilted[:-1])
    np.testing.assert_array_equal(result["sink.length"][1:], np.where(count[:-1] % 2 == 1, 3, 4))
    np.testing.assert_array_equal(result["sink.mode_value"][1:], result["stair.mode"][:-1])


def test_fmi3_ports_connect_to_fmi2_ones(tmp_path, typed, fmu_dir):
    """An FMI 3.0 sink (pythonfmu3, on our FMI 3.0 runtime: its Int32, Boolean and String calls)
    beside the FMI 2.0 loop and stair: Integer -> Int32, Boolean -> Boolean, String -> String,
    Real -> Float64, carried at the same point and recorded."""
    from pythonfmu3.builder import FmuBuilder

    sink3 = tmp_path / "Sink3.fmu"
    finish_fmu(FmuBuilder.build_FMU(HERE / "sink3.py", dest=tmp_path / "draft"), sink3, "Sink3", compile_runtime(3), 3)
    assert validate_fmu(str(sink3)) == []
    connections = [
        "plant.theta_b -> stair.theta_b",
        "plant.theta_b -> sink3.theta_b",
        "stair.count -> sink3.n",
        "stair.tilted -> sink3.flag",
        "stair.label -> sink3.text",
    ]
    path = scenario(tmp_path, typed, "[stair]\ngain = 3\n", connect=connections)
    path.write_text(path.read_text().replace("[system.fmus]\n", f'[system.fmus]\nsink3 = "{sink3}"\n'))
    setup = bind(load(path), fmu_dir)
    result = simulate(setup.system, setup.settings, setup.sources, setup.events)
    assert result.complete, result.message
    count = result["stair.count"]
    np.testing.assert_array_equal(count, 3 * np.round(result["time"] / STEP))
    np.testing.assert_array_equal(result["sink3.twice"], 2 * count)
    np.testing.assert_array_equal(result["sink3.negated"], 1 - result["stair.tilted"])
    np.testing.assert_array_equal(result["sink3.length"], np.where(count % 2 == 1, 3, 4))
    np.testing.assert_array_equal(result["sink3.rate"], 3.0 * result["plant.theta_b"])
    # the exports hold FMI 2.0 FMUs only (SSP 1.0 predates FMI 3.0): a clear refusal, nothing written
    package = tmp_path / "typed.ssp"
    assert main(["export-ssp", str(path), "--fmus", str(fmu_dir), "-o", str(package)]) == 2
    assert not package.exists()


def test_a_checkpoint_needs_fmus_that_can_serialize_their_state(tmp_path, typed, fmu_dir, capsys):
    """pythonfmu's slaves say canGetAndSetFMUstate false (and keep only their variables in a state:
    the stair's step count would be lost): a checkpointing run of them is one line, exit 2."""
    from wip_fmu.cosim.snapshot import Checkpoints, SnapshotError

    path = scenario(tmp_path, typed, "")
    with bind(load(path), fmu_dir) as setup, pytest.raises(SnapshotError, match="stair: its FMU does not say"):
        setup.run(checkpoints=Checkpoints(200, lambda _snapshot: None))
    out = tmp_path / "out"
    code = main(["run", str(path), "-o", str(out), "-q", "--fmus", str(fmu_dir), "--checkpoint-every", "0.2"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "canGetAndSetFMUstate" in err[-1], err
    assert not out.exists()


def test_the_runtime_refuses_the_state_calls_its_model_description_does_not_declare(typed):
    """The FMU itself, not only our master, answers the state calls of a slave that declares no
    state capability with fmi2Error and a log line naming the call and the capability: never an
    OK for a state that would keep only part of the slave (the stair's step count)."""
    import zipfile

    from wip_fmu.cosim.slave import FmuError, open_slave

    with zipfile.ZipFile(typed["stair"]) as archive:
        assert "state=" not in archive.read("resources/runtime.txt").decode()
    slave = open_slave(typed["stair"], "stair")
    try:
        slave.initialize(0.0, {})
        with pytest.raises(FmuError) as refused:
            slave.get_state()
        assert refused.value.call == "fmi2GetFMUstate" and refused.value.status == 3
        assert "does not declare canGetAndSetFMUstate" in refused.value.log[-1], refused.value.log
    finally:
        slave.free()
