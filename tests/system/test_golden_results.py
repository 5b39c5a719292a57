"""Behaviour kept: every shipped scenario's results.csv, written by the command line, byte for byte
the file recorded in tests/data/golden_results.json (at the commit it names; see golden.py)."""

import json

import pytest

from .golden import RECORD, SCENARIOS, results_sha256

pytestmark = pytest.mark.slow

RECORDED = json.loads(RECORD.read_text())


def test_the_record_covers_every_shipped_scenario():
    assert sorted(RECORDED["results.csv sha256"]) == [s.stem for s in SCENARIOS]


@pytest.mark.parametrize("scenario", SCENARIOS, ids=lambda p: p.stem)
def test_results_csv_is_byte_identical_to_the_record(scenario, fmus, tmp_path):
    fmu_dir = next(iter(fmus.values())).parent
    digest = results_sha256(scenario, fmu_dir, tmp_path / scenario.stem)
    assert digest == RECORDED["results.csv sha256"][scenario.stem], (
        f"{scenario.name}: results.csv differs from the one recorded at {RECORDED['commit'][:7]}"
    )
