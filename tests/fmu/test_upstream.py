"""The upstream versions we are coupled to: a test here fails when a pin moves, so that the code
that depends on it is looked at again (wip_fmu.build, wip_fmu.cosim.slave.Slave.raw)."""

import os
import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from importlib import metadata
from pathlib import Path

import pytest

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


PROBE = """
import sys
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave

description = read_model_description(sys.argv[1])
ref = next(v.valueReference for v in description.modelVariables if v.name == "theta_b")
slave = FMU3Slave(
    guid=description.guid, unzipDirectory=extract(sys.argv[1]), modelIdentifier="Sink3", instanceName="probe"
)
slave.instantiate(logMessage=lambda *_: None)
try:
    slave.setInt32([ref], [1])  # theta_b is a Float64: pythonfmu3's set_int32 raises a TypeError
    print(0)
except FMICallException as error:
    print(error.status)
"""


def test_pythonfmu3_is_pinned_and_its_binary_has_the_traps_our_runtime_replaces(tmp_path):
    """The traps of pythonfmu3 0.3.4 that wip_fmu/native/fmi3_runtime.c exists for (README, "Known
    pythonfmu 0.7.0 and pythonfmu3 0.3.4 traps"): its binary needs Python in the process and answers
    any Python exception with fmi3Fatal; its update_discrete_states result misnames a field."""
    import pythonfmu3
    from pythonfmu3.builder import FmuBuilder
    from pythonfmu3.modelexchange import Fmi3UpdateDiscreteStatesResult

    assert requirement("pythonfmu3") == f"pythonfmu3=={metadata.version('pythonfmu3')}"
    binary = Path(pythonfmu3.__file__).parent / "resources" / "binaries" / "x86_64-linux" / "libpythonfmu-export.so"
    if shutil.which("readelf") is None or shutil.which("nm") is None:
        pytest.skip("binutils (readelf, nm) not installed")
    needed = subprocess.run(["readelf", "-d", str(binary)], capture_output=True, text=True, check=True).stdout
    undefined = subprocess.run(["nm", "-D", "--undefined-only", str(binary)], capture_output=True, text=True).stdout
    libraries = [line.split("[")[-1].rstrip("]") for line in needed.splitlines() if "(NEEDED)" in line]
    assert libraries and not [name for name in libraries if name.startswith("libpython3")]
    assert re.search(r"\bU Py\w+", undefined)  # Python's C API, from whatever process loads it
    sink3 = FmuBuilder.build_FMU(Path(__file__).parents[1] / "system" / "typed" / "sink3.py", dest=tmp_path)
    env = {**os.environ, "TMPDIR": str(tmp_path)}  # fmpy's extract() folder goes with the test's
    done = subprocess.run(
        [sys.executable, "-c", PROBE, str(sink3)], capture_output=True, text=True, timeout=120, env=env
    )
    assert done.stdout.split()[-1] == "4", done.stderr[-2000:]  # fmi3Fatal, not fmi3Error
    fields = Fmi3UpdateDiscreteStatesResult.__dataclass_fields__
    assert "discreteStateNeedsUpdate" in fields and "discreteStatesNeedUpdate" not in fields
