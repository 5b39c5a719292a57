"""Shared fixtures: the FMUs of each FMI version, built once per test session from the working tree;
each test's layer as a marker, from its folder (unit, fmu, system; see pyproject.toml); and a check
that the session leaves no extracted FMU in the temporary folder."""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest

from wip_fmu.build import build_fmus

TESTS = Path(__file__).parent
#: the layers, by folder: what a test of each may use
LAYERS = ("unit", "fmu", "system")
#: the fixtures that build FMUs, which unit tests do without
FMU_FIXTURES = {"fmus", "fmus3"}


def _extracted_fmus(folder: Path | None = None) -> set[Path]:
    """The folders in ``folder`` (the temporary folder) that hold an unpacked FMU (fmpy's extract() makes them)."""
    return {p.parent for p in (folder or Path(tempfile.gettempdir())).glob("*/modelDescription.xml")}


@pytest.fixture(autouse=True)
def own_temporary_folder(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch
):
    """Each test's temporary files (and its subprocesses', and the C libraries') in a folder of its
    own, which pytest removes with its older runs; a test that leaves an unpacked FMU there fails,
    but for one marked ``killed_workers`` (a process killed mid-run cannot clean up)."""
    folder = tmp_path_factory.mktemp("TMPDIR")
    monkeypatch.setenv("TMPDIR", str(folder))
    monkeypatch.setattr(tempfile, "tempdir", None)  # tempfile reads TMPDIR again
    yield
    left = _extracted_fmus(folder)
    if left and request.node.get_closest_marker("killed_workers") is None:
        pytest.fail(
            f"the test left {len(left)} unpacked FMU(s) in its TMPDIR: {', '.join(sorted(p.name for p in left))}"
        )


def pytest_sessionstart(session: pytest.Session) -> None:
    session.config.stash[_BEFORE] = _extracted_fmus()


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """Fail a session whose tests left an unpacked FMU behind (a leak of 9 MB a time filled a disk)."""
    left = sorted(_extracted_fmus() - session.config.stash.get(_BEFORE, set()))
    if left:
        print(
            f"\nthe tests left {len(left)} unpacked FMU(s) in {tempfile.gettempdir()}: {', '.join(map(str, left[:5]))}"
        )
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


_BEFORE = pytest.StashKey[set]()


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
    """Paths of the freshly built FMUs (those of ``wip_fmu.registry``), by model name."""
    return {path.stem: path for path in build_fmus(tmp_path_factory.mktemp("fmus"))}


@pytest.fixture(scope="session")
def fmus3(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The same FMUs as FMI 3.0 FMUs (``build_fmus(fmi=3)``), by model name."""
    return {path.stem: path for path in build_fmus(tmp_path_factory.mktemp("fmus3"), fmi=3)}
