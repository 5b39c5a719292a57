"""The FMI 3.0 FMUs on wip-fmu's FMI 3.0 runtime (native/fmi3_runtime.c): in a C host with no
Python in its process (Co-Simulation, and Model Exchange integrated by the host), every misuse
refused with fmi3Error in a fresh process that must not crash, the interfaces each FMU offers,
and reproducible builds."""

from __future__ import annotations

import ctypes
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Model

from wip_fmu.build import RUNTIME_CONFIG, build_fmus
from wip_fmu.cosim.slave import open_slave
from wip_fmu.native.platforms import PLATFORMS, host_platform, platforms_in

from .helpers import run, without_carried
from .misuse_host import CASES, CASES3, EXCHANGE, in_fresh_process
from .test_hosts import OUTPUTS, in_c_host, reference_value

pytestmark = pytest.mark.interop

HERE = Path(__file__).parent
STEPS, H = 20, 1e-3


def in_c_host3(
    c_host3: Path,
    fmu: Path,
    folder: Path,
    output: str,
    *mode: str,
    token: str | None = None,
    env: dict | None = None,
    prefix: tuple[str, ...] = (),
):
    """``c_host3`` on ``fmu`` unpacked into ``folder``, run under the command ``prefix`` (a namespace)."""
    zipfile.ZipFile(fmu).extractall(folder)
    description = read_model_description(str(fmu))
    binary = folder / "binaries" / "x86_64-linux" / f"{fmu.stem}.so"
    ref = next(v.valueReference for v in description.modelVariables if v.name == output)
    command = [*prefix, str(c_host3), str(binary), f"{folder / 'resources'}/", token or description.guid, str(ref)]
    # no Python in the process and nothing preloaded: only PATH is passed on
    return subprocess.run(
        [*command, str(STEPS), str(H), *mode],
        capture_output=True,
        text=True,
        timeout=120,
        env={"PATH": "/usr/bin:/bin", **(env or {})},
    )


@pytest.mark.parametrize("name", list(OUTPUTS))
def test_runs_in_a_c_host_without_python(fmus3, c_host3, tmp_path, name):
    done = in_c_host3(c_host3, fmus3[name], tmp_path, OUTPUTS[name])
    assert done.returncode == 0, done.stderr
    with open_slave(fmus3[name], "reference") as slave:
        slave.initialize(0.0)
        run(slave, STEPS, H, [OUTPUTS[name]])
        assert float(done.stdout) == slave.get_one(OUTPUTS[name])


def euler_in_python(fmu: Path, output: str) -> float:
    """The C host's forward Euler, done here through fmpy on the same FMU."""
    description = read_model_description(str(fmu))
    folder = extract(str(fmu))
    model = FMU3Model(guid=description.guid, unzipDirectory=folder, modelIdentifier=fmu.stem, instanceName="euler")
    model.instantiate()
    model.enterInitializationMode(startTime=0.0)
    model.exitInitializationMode()
    while model.updateDiscreteStates()[0]:
        pass
    model.enterContinuousTimeMode()
    n = model.getNumberOfContinuousStates()
    x, dx = (ctypes.c_double * n)(), (ctypes.c_double * n)()
    model.getContinuousStates(x, n)
    for k in range(STEPS):
        model.getContinuousStateDerivatives(dx, n)
        for i in range(n):
            x[i] += H * dx[i]
        model.setTime((k + 1) * H)
        model.setContinuousStates(x, n)
        model.completedIntegratorStep()
    ref = next(v.valueReference for v in description.modelVariables if v.name == output)
    value = model.getFloat64([ref])[0]
    model.terminate()
    model.freeInstance()
    shutil.rmtree(folder, ignore_errors=True)
    return value


def test_model_exchange_in_a_c_host_without_python(fmus3, c_host3, tmp_path):
    """The host integrates (forward Euler): the same numbers as the same steps in a Python host,
    and within Euler's error of the co-simulation plant (its own integrator, the same equations)."""
    done = in_c_host3(c_host3, fmus3["WipPlant"], tmp_path, "theta_b", "me")
    assert done.returncode == 0, done.stderr
    theta_b = float(done.stdout)
    assert theta_b == euler_in_python(fmus3["WipPlant"], "theta_b")
    with open_slave(fmus3["WipPlant"], "co-simulation") as slave:
        slave.initialize(0.0)
        run(slave, STEPS, H, ["theta_b"])
        exact = slave.get_one("theta_b")
    assert theta_b != exact and abs(theta_b - exact) < 1e-4  # Euler's global error: O(h) of a ~0.2 rad motion


def test_without_a_python_to_load_instantiate_says_what_it_tried(fmus3, c_host3, tmp_path):
    """The same loader as FMI 2.0's: its reasons reach FMI 3.0's logMessage, and WIP_FMU_LIBPYTHON points it."""
    fmu = tmp_path / "WipPlant.fmu"
    without_carried(fmus3["WipPlant"], fmu)
    done = in_c_host3(c_host3, fmu, tmp_path / "x", "theta_b")
    assert done.returncode == 3  # fmi3InstantiateCoSimulation returned NULL
    assert "fmi3InstantiateCoSimulation: no Python interpreter in the process" in done.stderr
    assert "the FMU carries none, and WIP_FMU_LIBPYTHON is not set" in done.stderr
    library = Path(sys.base_prefix) / "lib" / f"libpython{sys.version_info.major}.{sys.version_info.minor}.so.1.0"
    if not library.is_file():
        pytest.skip(f"{library} not found: this Python has no shared libpython")
    done = in_c_host3(c_host3, fmu, tmp_path / "y", "theta_b", env={"WIP_FMU_LIBPYTHON": str(library)})
    assert done.returncode == 0, done.stderr


def test_a_wrong_token_is_refused(fmus3, c_host3, tmp_path):
    token = "{00000000-0000-0000-0000-000000000000}"
    done = in_c_host3(c_host3, fmus3["WipPlant"], tmp_path, "theta_b", token=token)
    assert done.returncode == 3  # fmi3InstantiateCoSimulation returned NULL
    assert f"instantiationToken '{token}' refused" in done.stderr


def test_an_interface_the_fmu_does_not_offer_is_refused(fmus3, c_host3, tmp_path):
    """The observer is co-simulation only: its model description has no ModelExchange."""
    done = in_c_host3(c_host3, fmus3["WipObserver"], tmp_path, OUTPUTS["WipObserver"], "me")
    assert done.returncode == 3
    assert "fmi3InstantiateModelExchange: this FMU offers no ModelExchange" in done.stderr


@pytest.mark.parametrize("name", list(OUTPUTS))
def test_the_runtime_serves_the_interfaces_of_the_model_description(fmus3, name):
    with zipfile.ZipFile(fmus3[name]) as fmu:
        config = fmu.read(RUNTIME_CONFIG).decode().splitlines()
        binaries = [n for n in fmu.namelist() if n.startswith("binaries/")]
        sources = [n for n in fmu.namelist() if n.startswith("sources/")]
    description = read_model_description(str(fmus3[name]))
    declared = ["CoSimulation"] + (["ModelExchange"] if description.modelExchange else [])
    assert [line.split("=", 1)[1] for line in config if line.startswith("interface=")] == declared
    # ours, one per platform, not pythonfmu3's
    assert sorted(binaries) == sorted(PLATFORMS[p].binary(3, name) for p in platforms_in(binaries))
    assert host_platform().name in platforms_in(binaries)  # type: ignore[union-attr]
    assert sources == []  # pythonfmu3's C++ sources, which build its binary, are left out


NAMES = list(OUTPUTS)
ALL = {**CASES, **CASES3}


@pytest.mark.parametrize("case", [*ALL, *EXCHANGE])
def test_misuse_is_refused_and_never_crashes_the_host(fmus3, case):
    """Each case 20 times in one fresh process, on one of the four FMUs in turn (Model Exchange on the plant)."""
    fmu = fmus3["WipPlant"] if case in EXCHANGE else fmus3[NAMES[list(ALL).index(case) % len(NAMES)]]
    in_fresh_process(fmu, case, 20)


def test_two_builds_are_byte_identical(fmus3, tmp_path):
    again = {path.stem: path.read_bytes() for path in build_fmus(tmp_path, fmi=3)}
    assert again == {name: path.read_bytes() for name, path in fmus3.items()}


@pytest.mark.parametrize("threads", [1, 4])
def test_a_host_that_calls_a_freed_instance_gets_an_error_and_lives(fmus, fmus3, c_host, c_host3, tmp_path, threads):
    """FMI++ calls fmi2Terminate on an instance it already freed (issue 40): after fmiXFreeInstance,
    Terminate, DoStep and GetReal / GetFloat64 on the same pointer answer an error, a second free is
    left alone, and the host lives to print the value it read before (FMI 2.0 with 1 and 4 threads)."""
    after = {"C_HOST_AFTER_FREE": "1"}
    done = in_c_host(c_host, fmus["WipObserver"], tmp_path / "2", after, threads=threads)
    assert done.returncode == 0, (done.returncode, done.stderr)
    assert [float(v) for v in done.stdout.split()] == [reference_value(fmus["WipObserver"])] * threads
    if threads == 1:
        done = in_c_host3(c_host3, fmus3["WipObserver"], tmp_path / "3", OUTPUTS["WipObserver"], env=after)
        assert done.returncode == 0, (done.returncode, done.stderr)
        assert float(done.stdout) == reference_value(fmus["WipObserver"])
