"""A run takes the instances the scenario's check opened (``bind(..., keep=True)``), reset: each
FMU is opened once for the check and the run, the results are those of new instances bit for bit,
and an instance no run takes, or one that does not reset, is freed (and its files removed when they
were unpacked into a temporary folder rather than the cache)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from wip_fmu.cosim import slave as slaves
from wip_fmu.cosim import unpacked
from wip_fmu.scenario import ScenarioError, bind, binding, load

ROOT = Path(__file__).parents[2]


def shipped(name: str, stop: float, step: float = 1e-4):
    loaded = load(ROOT / "scenarios" / f"{name}.toml")
    return replace(loaded, settings=replace(loaded.settings, stop=stop, step=step))


@pytest.fixture
def scenario():
    return shipped("paper", 0.1)


@pytest.fixture
def opened(monkeypatch):
    """Every slave opened, in order."""
    slaves_opened: list[slaves.Slave] = []

    def counted(fmu, name, *rest):
        slaves_opened.append(slaves.open_slave(fmu, name, *rest))
        return slaves_opened[-1]

    monkeypatch.setattr(binding, "open_slave", counted)
    return slaves_opened


def names(opened) -> list[str]:
    return sorted(s.name for s in opened)


def all_freed(opened) -> bool:
    return bool(opened) and all(s.fmu is None for s in opened)


def run(scenario, fmus, keep: bool):
    with bind(scenario, next(iter(fmus.values())).parent, keep=keep) as setup:
        return setup.run()


@pytest.mark.parametrize("name, stop", [("paper", 0.1), ("saturation", 4.2)])  # saturation: an event at 4 s
def test_a_kept_check_opens_each_fmu_once_and_gives_the_same_bits(name, stop, fmus, opened):
    scenario = shipped(name, stop, 1e-3)
    kept = run(scenario, fmus, keep=True)
    assert names(opened) == ["controller", "observer", "plant"] and all_freed(opened)
    opened.clear()
    new = run(scenario, fmus, keep=False)
    assert names(opened) == ["controller", "controller", "observer", "observer", "plant", "plant"]
    assert kept.complete and np.array_equal(kept.data, new.data) and kept.columns == new.columns
    assert all_freed(opened)


def test_kept_instances_that_no_run_takes_are_freed(scenario, fmus, opened):
    with bind(scenario, next(iter(fmus.values())).parent, keep=True) as setup:
        assert len(setup.checked) == 3 and not any(s.fmu is None for s in opened)
    assert not setup.checked and all_freed(opened)


def test_without_the_cache_the_temporary_folders_are_removed_with_the_instances(scenario, fmus, monkeypatch):
    monkeypatch.setattr(unpacked, "_cache", lambda: None)  # a cache folder of another user's
    with bind(scenario, next(iter(fmus.values())).parent, keep=True) as setup:
        folders = set(unpacked.EXTRACTED)
        assert len(setup.checked) == 3 and len(folders) == 3 and all(Path(f).is_dir() for f in folders)
    assert not unpacked.EXTRACTED and not any(Path(f).exists() for f in folders)


def test_a_check_that_refuses_a_value_frees_what_it_kept(fmus, tmp_path, opened):
    bad = tmp_path / "bad.toml"
    bad.write_text("[simulation]\nstop = 0.1\n[controller]\nT_f = -1.0\n")  # the controller refuses it
    with pytest.raises(ScenarioError, match="controller.T_f"):
        bind(load(bad), next(iter(fmus.values())).parent, keep=True)
    assert all_freed(opened)


def test_an_instance_that_does_not_reset_is_replaced_by_a_new_one(scenario, fmus, opened, monkeypatch):
    def refused(self):
        raise slaves.FmuError(self.name, "fmi2Reset", 0.0, 3, ["fmi2Reset: refused"])

    monkeypatch.setattr(slaves.Slave, "reset", refused)
    result = run(scenario, fmus, keep=True)
    assert len(opened) == 6 and result.complete and all_freed(opened)
