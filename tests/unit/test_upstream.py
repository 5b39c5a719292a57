"""The upstream versions we are coupled to: a test here fails when a pin moves, so that the code
that depends on it is looked at again (wip_fmu.build, wip_fmu.cosim.slave.Slave.raw)."""

import re
import tomllib
import zipfile
from importlib import metadata
from pathlib import Path

PYPROJECT = tomllib.loads((Path(__file__).parents[2] / "pyproject.toml").read_text())


def requirement(name: str) -> str:
    return next(r for r in PYPROJECT["project"]["dependencies"] if re.match(rf"{name}\b", r))


def test_pythonfmu_is_the_pinned_version_and_writes_what_build_finishes(fmus):
    assert requirement("pythonfmu") == f"pythonfmu=={metadata.version('pythonfmu')}"
    # what wip_fmu.build.finish_fmu relies on in pythonfmu's archive: the slave module's name
    with zipfile.ZipFile(next(iter(fmus.values()))) as archive:
        assert "resources/slavemodule.txt" in archive.namelist()


def test_fmpy_is_within_its_bounds_and_keeps_its_function_table(fmus):
    from fmpy.fmi2 import FMU2Slave  # noqa: F401 - the class Slave drives

    from wip_fmu.cosim.slave import Slave

    low, high = re.match(r"fmpy>=([\d.]+),<([\d.]+)", requirement("fmpy")).groups()
    version = tuple(int(x) for x in metadata.version("fmpy").split(".")[:3])
    assert tuple(map(int, low.split("."))) <= version < tuple(map(int, high.split(".")))
    with Slave(next(iter(fmus.values())), "table") as slave:
        for name in ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal"):
            assert callable(slave.raw(name))
