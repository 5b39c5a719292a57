"""Shared fixtures: the FMUs of each FMI version, built once per test session from the working tree;
and each test's layer as a marker, from its folder (unit, fmu, system; see pyproject.toml)."""

from __future__ import annotations

from pathlib import Path

import pytest

from wip_fmu.build import build_fmus

TESTS = Path(__file__).parent
#: the layers, by folder: what a test of each may use
LAYERS = ("unit", "fmu", "system")
#: the fixtures that build FMUs, which unit tests do without
FMU_FIXTURES = {"fmus", "fmus3"}


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        layer = Path(item.path).relative_to(TESTS).parts[0]
        if layer not in LAYERS:
            raise pytest.UsageError(f"{item.nodeid}: a test lives in one of tests/{', tests/'.join(LAYERS)}")
        if layer == "unit" and FMU_FIXTURES & set(getattr(item, "fixturenames", ())):
            raise pytest.UsageError(f"{item.nodeid}: a unit test builds no FMU: move it to tests/fmu or tests/system")
        item.add_marker(layer)


@pytest.fixture(scope="session")
def fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Paths of the freshly built FMUs (WipPlant, WipObserver, WipController, WipLqr), by model name."""
    return {path.stem: path for path in build_fmus(tmp_path_factory.mktemp("fmus"))}


@pytest.fixture(scope="session")
def fmus3(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The same FMUs as FMI 3.0 FMUs (``build_fmus(fmi=3)``), by model name."""
    return {path.stem: path for path in build_fmus(tmp_path_factory.mktemp("fmus3"), fmi=3)}
