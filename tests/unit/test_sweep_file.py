"""Sweep files: the runs they make, the values they set, and one-line errors."""

from pathlib import Path

import numpy as np
import pytest

from wip_fmu.errors import InputError
from wip_fmu.study.sweep_file import load, with_values

SCENARIO = Path(__file__).parents[2] / "scenarios" / "paper.toml"


def sweep_file(tmp_path, text):
    path = tmp_path / "s.toml"
    path.write_text(f'scenario = "{SCENARIO}"\n' + text)
    return path


def test_a_grid_is_every_combination(tmp_path):
    sweep = load(
        sweep_file(
            tmp_path,
            """
[[parameter]]
key = "plant.m_b"
values = [60.0, 80.0, 100.0]
[[parameter]]
key = "initial.theta_b"
start = -0.3
stop = -0.1
count = 2
""",
        )
    )
    runs = sweep.runs()
    assert len(runs) == 6
    assert {(r["plant.m_b"], r["initial.theta_b"]) for r in runs} == {
        (m, t) for m in (60.0, 80.0, 100.0) for t in (-0.3, -0.1)
    }


def test_a_monte_carlo_sample_is_seeded_and_has_its_distribution(tmp_path):
    text = """mode = "monte-carlo"
samples = 4000
seed = {seed}
[[parameter]]
key = "plant.m_b"
uniform = [60.0, 120.0]
[[parameter]]
key = "plant.I_b"
normal = [66.0, 5.0]
"""
    first, again, other = (load(sweep_file(tmp_path, text.format(seed=s))).runs() for s in (1, 1, 2))
    assert first == again and first != other
    masses = np.array([r["plant.m_b"] for r in first])
    inertias = np.array([r["plant.I_b"] for r in first])
    assert masses.min() >= 60.0 and masses.max() <= 120.0 and abs(masses.mean() - 90.0) < 1.5
    assert abs(inertias.mean() - 66.0) < 0.5 and abs(inertias.std() - 5.0) < 0.3


def test_values_are_set_at_their_keys():
    document = {"simulation": {"step": 1e-4, "output_interval": 1e-3}, "disturbance": [{"kind": "sine", "omega": 2}]}
    changed = with_values(document, {"plant.m_b": 90.0, "disturbance[1].omega": 3.0, "simulation.step": 2e-3}, SCENARIO)
    assert changed["plant"] == {"m_b": 90.0} and changed["disturbance"][0]["omega"] == 3.0
    assert "output_interval" not in changed["simulation"]  # finer than the new step: dropped, as --step does
    assert document["disturbance"][0]["omega"] == 2 and "plant" not in document  # the base is untouched


@pytest.mark.parametrize(
    "text, reason",
    [
        ("[[parameter]]\nkey = 'plant..m_b'\nvalues = [1.0]\n", "is not a scenario key"),
        ("[[parameter]]\nkey = 'plant.m_b'\n", "give values = [...] or start, stop and count"),
        ("[[parameter]]\nkey = 'plant.m_b'\nvalues = []\n", "non-empty list of numbers"),
        ("[[parameter]]\nkey = 'plant.m_b'\nstart = 1.0\nstop = 2.0\ncount = 1\n", "count: must be >= 2"),
        ("mode = 'monte-carlo'\n[[parameter]]\nkey = 'plant.m_b'\nuniform = [1.0, 2.0]\n", "samples"),
        ("mode = 'monte-carlo'\nsamples = 3\n[[parameter]]\nkey = 'plant.m_b'\nuniform = [2.0, 1.0]\n", "low < high"),
        ("[[parameter]]\nkey = 'disturbance[3].omega'\nvalues = [1.0]\n", "the scenario has no disturbance[3]"),
        ("[[parameter]]\nkey = 'simulation.step'\nvalues = [-1.0]\n", "simulation.step: must be > 0"),
        ("", "give at least one [[parameter]]"),
        ("runs = 3\n[[parameter]]\nkey = 'plant.m_b'\nvalues = [1.0]\n", "runs: unknown key"),
    ],
)
def test_bad_sweep_files_are_one_line(tmp_path, text, reason):
    path = sweep_file(tmp_path, text)
    with pytest.raises(InputError) as error:  # what the command line answers with exit 2
        load(path)
    assert reason in str(error.value) and "\n" not in str(error.value) and str(path) in str(error.value)


@pytest.mark.parametrize(
    "name, runs",
    [
        ("sampling_rate", 16),
        ("controller_rate", 64),
        ("lqr_vs_tsmc", 360),
        ("mass_mismatch_mc", 200),
        ("computation_delay", 52),
    ],
)
def test_the_shipped_sweeps_load(name, runs):
    sweep = load(Path(__file__).parents[2] / "sweeps" / f"{name}.toml")
    assert len(sweep.runs()) == runs and sweep.description
