"""The FMUs in hosts other than our master: a C program with no Python in it, other Python
interpreters, every misuse in a fresh process, and reproducible builds."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from wip_fmu.build import build_disturbance_fmu, build_fmus
from wip_fmu.cosim.slave import open_slave
from wip_fmu.model import disturbances
from wip_fmu.native import SOURCES as RUNTIME_SOURCES
from wip_fmu.registry import FMUS

from .helpers import run, without_carried
from .misuse_host import CASES, in_fresh_process

pytestmark = pytest.mark.interop

HERE = Path(__file__).parent
#: one output of each FMU to compare between hosts: its first number
OUTPUTS = {entry.name: entry.numeric_outputs()[0] for entry in FMUS}
STEPS, H = 20, 1e-3


def extract(fmu: Path, folder: Path) -> tuple[Path, str, str]:
    """The FMU unpacked into ``folder``: its binary, resources URI and GUID."""
    zipfile.ZipFile(fmu).extractall(folder)
    md = read_model_description(str(fmu))
    binary = folder / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    return binary, (folder / "resources").as_uri(), md.guid


def value_reference(fmu: Path, name: str) -> int:
    return next(v.valueReference for v in read_model_description(str(fmu)).modelVariables if v.name == name)


def in_c_host(
    c_host: Path,
    fmu: Path,
    folder: Path,
    env: dict[str, str] | None = None,
    guid: str | None = None,
    threads: int = 1,
    prefix: tuple[str, ...] = (),
):
    """``c_host`` on ``fmu`` unpacked into ``folder``, run under the command ``prefix`` (a namespace)."""
    binary, resources, own = extract(fmu, folder)
    ref = value_reference(fmu, OUTPUTS[fmu.stem])
    command = [*prefix, str(c_host), str(binary), resources, guid or own, str(ref), str(STEPS), str(H), str(threads)]
    # no Python in the process and nothing preloaded: only PATH is passed on
    return subprocess.run(
        command, capture_output=True, text=True, timeout=120, env={"PATH": "/usr/bin:/bin", **(env or {})}
    )


def reference_value(fmu: Path) -> float:
    with open_slave(fmu, "reference") as slave:
        slave.initialize(0.0)
        run(slave, STEPS, H, [OUTPUTS[fmu.stem]])
        return slave.get_one(OUTPUTS[fmu.stem])


@pytest.mark.parametrize("name", list(OUTPUTS))
def test_runs_in_a_c_host_without_python(fmus, c_host, tmp_path, name):
    done = in_c_host(c_host, fmus[name], tmp_path)
    assert done.returncode == 0, done.stderr
    assert float(done.stdout) == reference_value(fmus[name])


def test_instances_started_at_once_in_threads_of_a_c_host_share_one_interpreter(fmus, c_host, tmp_path):
    """The first instantiations race to find and start the interpreter: one wins, all run."""
    done = in_c_host(c_host, fmus["WipObserver"], tmp_path, threads=8)
    assert done.returncode == 0, done.stderr
    assert [float(v) for v in done.stdout.split()] == [reference_value(fmus["WipObserver"])] * 8


def test_without_a_python_to_load_instantiate_says_what_it_tried(fmus, c_host, tmp_path):
    """An FMU stripped of its carried interpreter, in a host without Python: NULL and a line that
    names the way out, WIP_FMU_LIBPYTHON, which then points the runtime at a libpython."""
    fmu = tmp_path / "WipPlant.fmu"
    without_carried(fmus["WipPlant"], fmu)
    done = in_c_host(c_host, fmu, tmp_path / "x")
    assert done.returncode == 3  # fmi2Instantiate returned NULL
    assert "the FMU carries none, and WIP_FMU_LIBPYTHON is not set" in done.stderr
    done = in_c_host(c_host, fmu, tmp_path / "y", {"WIP_FMU_LIBPYTHON": "/nowhere/libpython3.11.so.1.0"})
    assert done.returncode == 3 and "WIP_FMU_LIBPYTHON names one that cannot be used" in done.stderr
    assert "/nowhere/libpython3.11.so.1.0" in done.stderr
    library = Path(sys.base_prefix) / "lib" / f"libpython{sys.version_info.major}.{sys.version_info.minor}.so.1.0"
    if not library.is_file():
        pytest.skip(f"{library} not found: this Python has no shared libpython")
    done = in_c_host(c_host, fmu, tmp_path / "z", {"WIP_FMU_LIBPYTHON": str(library)})
    assert done.returncode == 0, done.stderr


def test_a_wrong_guid_is_refused(fmus, c_host, tmp_path):
    done = in_c_host(c_host, fmus["WipPlant"], tmp_path, guid="{00000000-0000-0000-0000-000000000000}")
    assert done.returncode == 3 and "fmuGUID '{00000000-0000-0000-0000-000000000000}' refused" in done.stderr


def _interpreter(version: str) -> str | None:
    """A python3.x: pyenv's build (libpython shared) if there is one, else the one on PATH."""
    found = sorted((Path.home() / ".pyenv" / "versions").glob(f"{version}.*/bin/python{version}"))
    return str(found[-1]) if found else shutil.which(f"python{version}")


INTERPRETERS = {
    "python3.11 (Debian, static)": "/usr/bin/python3.11",
    "python3.12": _interpreter("3.12"),
    "python3.13": _interpreter("3.13"),
    "this Python": sys.executable,
}


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("label", list(INTERPRETERS))
def test_runs_in_other_python_interpreters(request, label, fmi):
    """A ctypes host (bare_host.py) in each interpreter, with neither site packages nor the user's
    (-I -S): the FMU of each FMI version uses the interpreter it finds."""
    fmus = request.getfixturevalue("fmus3" if fmi == 3 else "fmus")
    python = INTERPRETERS[label]
    if not python or not Path(python).exists():
        pytest.skip(f"{label} is not installed here")
    probe = subprocess.run([python, "-c", "import sys; print(sys.version_info >= (3, 11))"], capture_output=True)
    if probe.returncode != 0 or probe.stdout.strip() != b"True":
        pytest.skip(f"{label} does not run or is older than 3.11")
    for name in ("WipPlant", "WipObserver"):
        done = subprocess.run(
            [python, "-I", "-S", str(HERE / "bare_host.py"), str(fmus[name]), OUTPUTS[name], str(STEPS), str(H)],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert done.returncode == 0, done.stderr
        assert float(done.stdout.splitlines()[0]) == reference_value(fmus[name])


NAMES = list(OUTPUTS)


@pytest.mark.parametrize("case", list(CASES))
def test_misuse_is_refused_and_never_crashes_the_host(fmus, case):
    """Each case 50 times in one fresh process, on one of the four FMUs in turn."""
    in_fresh_process(fmus[NAMES[list(CASES).index(case) % len(NAMES)]], case, 50)


def test_two_builds_are_byte_identical(fmus, tmp_path):
    again = {path.stem: path.read_bytes() for path in build_fmus(tmp_path)}
    assert again == {name: path.read_bytes() for name, path in fmus.items()}


def test_the_guid_changes_exactly_when_the_fmu_does(tmp_path):
    one = build_disturbance_fmu(tmp_path / "a", disturbances.Sum((disturbances.Step(1.0, 2.0),)))
    same = build_disturbance_fmu(tmp_path / "b", disturbances.Sum((disturbances.Step(1.0, 2.0),)))
    other = build_disturbance_fmu(tmp_path / "c", disturbances.Sum((disturbances.Step(1.0, 3.0),)))
    guid = {p.parent.name: read_model_description(str(p)).guid for p in (one, same, other)}
    assert guid["a"] == guid["b"] != guid["c"]


@pytest.mark.parametrize("which", range(len(RUNTIME_SOURCES)), ids=[p.name for p in RUNTIME_SOURCES])
def test_a_change_of_the_runtime_makes_the_built_fmus_stale(tmp_path, monkeypatch, which):
    """A change of either runtime, of a unit they share, of a header they include, or of the
    standard's headers."""
    from wip_fmu import bundle

    before = bundle.bundle_name()
    sources = list(bundle.RUNTIME_SOURCES)
    changed = tmp_path / sources[which].name
    changed.write_bytes(sources[which].read_bytes() + b"\n/* changed */\n")
    sources[which] = changed
    monkeypatch.setattr(bundle, "RUNTIME_SOURCES", tuple(sources))
    assert bundle.bundle_name() != before


def test_a_build_moves_each_fmu_in_whole(tmp_path, fmus):
    """A run that opens the FMU folder while another builds it reads a whole FMU, the old or the
    new: the archive is written beside its place and moved in (no temporary file is left)."""
    folder = tmp_path / "fmus"
    first = build_fmus(folder)
    inodes = {path.name: path.stat().st_ino for path in first}
    again = build_fmus(folder)
    assert sorted(p.name for p in folder.iterdir()) == sorted(p.name for p in again)
    assert all(path.stat().st_ino != inodes[path.name] for path in again)  # replaced, not rewritten in place
    for path in again:
        with zipfile.ZipFile(path) as archive:
            assert archive.testzip() is None
