"""`wip-fmu run --set KEY=VALUE`: a scenario key set for one run by the name a sweep gives it, the
same run as a scenario file with that value; recorded in summary.json and part of the scenario's
identity; every mistake one line, exit 2, nothing written."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from wip_fmu.cli import main

ROOT = Path(__file__).parents[2]
PAPER = ROOT / "scenarios" / "paper.toml"
SHORT = ["--stop", "0.3", "--step", "1e-3", "-q"]


def run(fmus, *args: object) -> int:
    return main(["run", *map(str, args), *SHORT, "--fmus", str(fmus["WipPlant"].parent)])


def test_a_key_set_on_the_command_line_is_the_scenario_with_that_value(fmus, tmp_path):
    edited = tmp_path / "paper.toml"
    text = PAPER.read_text()
    assert "m_b = 78.2" in text and "[controller]\n" in text and "u_max" not in text
    text = text.replace("m_b = 78.2", "m_b = 90.0").replace("[controller]\n", "[controller]\nu_max = 300.0\n")
    edited.write_text(text)
    run(fmus, edited, "-o", tmp_path / "file")
    run(fmus, PAPER, "-o", tmp_path / "set", "--set", "plant.m_b=90", "--set", "controller.u_max=300.0")
    assert (tmp_path / "set" / "results.csv").read_bytes() == (tmp_path / "file" / "results.csv").read_bytes()
    summary = json.loads((tmp_path / "set" / "summary.json").read_text())
    assert summary["scenario"]["set"] == ["plant.m_b=90", "controller.u_max=300.0"]
    plain = json.loads((tmp_path / "file" / "summary.json").read_text())
    assert summary["scenario"]["sha256"] != plain["scenario"]["sha256"]  # another scenario than the file's


def test_a_checkpoint_of_the_run_without_the_key_is_refused(fmus, tmp_path, capsys):
    run(fmus, PAPER, "-o", tmp_path / "plain", "--checkpoint-every", "0.1")
    checkpoint = sorted((tmp_path / "plain" / "checkpoints").glob("*.wipckpt"))[0]
    capsys.readouterr()
    code = run(fmus, PAPER, "-o", tmp_path / "set", "--set", "plant.m_b=90", "--resume", checkpoint)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "of another scenario" in err[0], err


@pytest.mark.parametrize(
    "assignment, message",
    [
        ("plant.m_b", "--set 'plant.m_b': write KEY=VALUE"),
        ("=3", "write KEY=VALUE"),
        ("disturbance[9].value=1", "--set disturbance[9].value: the scenario has no disturbance[9]"),
        ("plant..m_b=1", "--set plant..m_b: not a scenario key"),
        ("plant.m_b=-1", "plant.m_b: WipPlant 'plant': fmi2SetReal: m_b = -1.0 refused"),
        ("plant.mass=1", "has no variable 'mass'"),
        ("simulation.step='x'", "simulation.step: must be a number"),
    ],
)
def test_a_mistake_in_a_set_key_is_one_line_and_exit_2(fmus, tmp_path, capsys, assignment, message):
    code = run(fmus, PAPER, "-o", tmp_path / "out", "--set", assignment)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and message in err[0], err
    assert not (tmp_path / "out").exists()
