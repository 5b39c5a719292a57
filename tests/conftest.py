"""Shared fixtures: the FMUs of each FMI version, built once per test session from the working tree."""

from __future__ import annotations

from pathlib import Path

import pytest

from wip_fmu.build import build_fmus


@pytest.fixture(scope="session")
def fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Paths of the freshly built FMUs (WipPlant, WipObserver, WipController, WipLqr), by model name."""
    return {path.stem: path for path in build_fmus(tmp_path_factory.mktemp("fmus"))}


@pytest.fixture(scope="session")
def fmus3(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The same FMUs as FMI 3.0 FMUs (``build_fmus(fmi=3)``), by model name."""
    return {path.stem: path for path in build_fmus(tmp_path_factory.mktemp("fmus3"), fmi=3)}
