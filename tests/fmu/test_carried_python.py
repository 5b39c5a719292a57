"""The interpreter each FMU carries (native/carried.py): the FMUs on a machine whose every Python is
hidden, a carried interpreter that is damaged, its isolation, other Python FMUs in the same
process, and builds from venvs at other paths."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import sysconfig
import textwrap
import zipfile
from pathlib import Path

import pytest

from wip_fmu.build import RUNTIME_CONFIG
from wip_fmu.native.carried import LIBPYTHON
from wip_fmu.native.carried import folder as carried_folder
from wip_fmu.native.platforms import host_platform

from .helpers import python_places, rewritten
from .test_fmi3_runtime import in_c_host3
from .test_hosts import OUTPUTS, in_c_host, reference_value

pytestmark = pytest.mark.interop

ROOT = Path(__file__).parents[2]
LIMIT = 25 * 2**20  # an FMU's size with three platforms' interpreters (issue 39)
PLATFORM = host_platform().name  # type: ignore[union-attr]
FOLDER = carried_folder(PLATFORM)


def test_the_namespace_hides_every_python(hidden, c_host, fmus, tmp_path):
    """The control case: there, no interpreter starts and no libpython loads, though the same
    libpython loads outside; the FMUs run there on what they carry (the tests below)."""
    folders, files = python_places()
    interpreters = [p for p in files if p.name.startswith("python")] + [Path(sys.executable)]
    assert interpreters
    for python in interpreters:
        assert subprocess.run([*hidden, str(python), "-c", "pass"], capture_output=True).returncode != 0, python
    library = Path(sysconfig.get_config_var("LIBDIR")) / LIBPYTHON
    fmu = tmp_path / "WipPlant.fmu"
    from .helpers import without_carried

    without_carried(fmus["WipPlant"], fmu)
    outside = in_c_host(c_host, fmu, tmp_path / "a", {"WIP_FMU_LIBPYTHON": str(library)})
    assert outside.returncode == 0, outside.stderr
    inside = in_c_host(c_host, fmu, tmp_path / "b", {"WIP_FMU_LIBPYTHON": str(library)}, prefix=hidden)
    assert inside.returncode == 3 and str(library) in inside.stderr


@pytest.mark.parametrize("name", list(OUTPUTS))
def test_each_fmu_runs_where_no_python_is(hidden, c_host, c_host3, fmus, fmus3, tmp_path, name):
    """FMI 2.0 and 3.0, in the project's C hosts: fmpy's values on the full machine, to the last bit."""
    done = in_c_host(c_host, fmus[name], tmp_path / "2", prefix=hidden)
    assert done.returncode == 0, done.stderr
    assert float(done.stdout) == reference_value(fmus[name])
    done = in_c_host3(c_host3, fmus3[name], tmp_path / "3", OUTPUTS[name], prefix=hidden)
    assert done.returncode == 0, done.stderr
    assert float(done.stdout) == reference_value(fmus3[name])


def _fmucheck() -> str | None:
    found = os.environ.get("WIP_FMU_FMUCHECK") or str(Path.home() / ".cache/fmucheck/bin/fmuCheck.linux64")
    return found if Path(found).is_file() else None


@pytest.mark.parametrize("name", list(OUTPUTS))
def test_the_compliance_checker_passes_each_fmu_where_no_python_is(hidden, fmus, tmp_path, name):
    """fmuCheck (built as docs/tools.md says; WIP_FMU_FMUCHECK names another) simulates
    each FMU with its default experiment: 0 errors, and the FMU was instantiated."""
    checker = _fmucheck()
    if checker is None:
        pytest.skip("fmuCheck is not built here (docs/tools.md says how)")
    out = tmp_path / "out.csv"
    done = subprocess.run(
        [*hidden, checker, "-l", "4", "-o", str(out), "-h", "1e-3", "-s", "0.05", str(fmus[name])],
        capture_output=True,
        text=True,
        timeout=300,
        env={"PATH": "/usr/bin:/bin", "TMPDIR": str(tmp_path)},
    )
    report = done.stdout + done.stderr
    assert done.returncode == 0 and "FMU check summary" in report, report[-2000:]
    assert "FMU reported:\n\t0 warning(s) and error(s)" in report, report[-2000:]
    assert "Checker reported:\n\t0 Warning(s)\n\t0 Error(s)" in report, report[-2000:]
    assert out.read_text().count("\n") > 10


def test_the_container_of_the_paper_loop_runs_where_no_python_is(hidden, c_host, fmus, tmp_path):
    """fmucontainer's C binary loads our three FMUs and the disturbance's in one process without
    Python: the first starts the interpreter it carries, the others find it. theta_b after 2 s at
    1 ms as our Jacobi master's (the container exchanges as Jacobi does)."""
    from dataclasses import replace

    from fmpy import read_model_description

    from wip_fmu.cosim.master import simulate
    from wip_fmu.interop.export import export_container
    from wip_fmu.scenario import bind, load

    setup = bind(load(ROOT / "scenarios" / "paper.toml").with_settings(step=1e-3, stop=2.0), fmus["WipPlant"].parent)
    jacobi = simulate(setup.system, replace(setup.settings, algorithm="jacobi"), setup.sources, setup.events)
    container = export_container(setup, tmp_path / "loop.fmu")
    folder = tmp_path / "loop"
    zipfile.ZipFile(container).extractall(folder)
    description = read_model_description(str(container))
    ref = next(v.valueReference for v in description.modelVariables if v.name == "plant.theta_b")
    binary = folder / "binaries" / "linux64" / f"{description.coSimulation.modelIdentifier}.so"
    command = [str(c_host), str(binary), (folder / "resources").as_uri(), description.guid, str(ref), "2000", "1e-3"]
    env = {"PATH": "/usr/bin:/bin"}
    done = subprocess.run([*hidden, *command], capture_output=True, text=True, timeout=300, env=env)
    assert done.returncode == 0, done.stderr[-3000:]
    assert abs(float(done.stdout) - jacobi["plant.theta_b"][-1]) < 1e-6


def test_an_fmu_after_another_finds_what_only_it_carries(c_host, fmus, tmp_path):
    """The disturbance FMU imports modules that the plant's slaves do not (random, bisect): after
    the plant has started the interpreter it carries, the disturbance's own subset of the standard
    library is lent to it, and the disturbance gives its value as alone."""
    from wip_fmu.build import build_disturbance_fmu
    from wip_fmu.model import disturbances as dist

    from .test_hosts import extract, value_reference

    total = dist.Sum((dist.Noise(2.0, 3.0, 7), dist.Sine(1.0, 2.0, 0.3)))
    disturbance = build_disturbance_fmu(tmp_path / "d", total)
    ref = str(value_reference(disturbance, "tau_ex"))
    binary, uri, guid = extract(fmus["WipPlant"], tmp_path / "plant")
    values = []
    for folder, env in (("alone", {}), ("after", {"C_HOST_FIRST": f"{binary} {uri} {guid}"})):
        command = [str(c_host), *map(str, extract(disturbance, tmp_path / folder)), ref, "20", "1e-3"]
        done = subprocess.run(command, capture_output=True, text=True, env={"PATH": "/usr/bin:/bin", **env})
        assert done.returncode == 0, (folder, done.stderr)
        values.append(float(done.stdout))
    assert values[0] == values[1] == pytest.approx(total(0.02), rel=1e-12)


# --- a damaged carried interpreter ----------------------------------------------------------------


def _damaged(source: Path, target: Path, what: str) -> None:
    libpython, stdlib = f"resources/{FOLDER}/{LIBPYTHON}", f"resources/{FOLDER}/stdlib.zip"

    def change(name: str, data: bytes) -> bytes | None:
        if what == "no libpython" and name == libpython:
            return None
        if what == "truncated stdlib" and name == stdlib:
            return data[: len(data) // 2]
        if what == "libpython for AArch64" and name == libpython:
            return data[:18] + (183).to_bytes(2, "little") + data[20:]  # e_machine: EM_AARCH64
        if what == "a newer glibc" and name == RUNTIME_CONFIG:
            glibc = f"{PLATFORM}:glibc=".encode()
            return b"\n".join(glibc + b"9.99" if line.startswith(glibc) else line for line in data.split(b"\n"))
        return data

    rewritten(source, target, change)


DAMAGES = {
    "no libpython": f"{FOLDER}/{LIBPYTHON} is missing",
    "truncated stdlib": f"{FOLDER}/stdlib.zip has",
    "libpython for AArch64": "an ELF file for AArch64 (64-bit, machine 183), not for x86-64",
    "a newer glibc": "needs glibc 9.99 or newer; this machine has glibc",
}


@pytest.mark.parametrize("what", list(DAMAGES))
def test_a_damaged_carried_interpreter_gets_null_and_one_line(c_host, c_host3, fmus, fmus3, tmp_path, what):
    """In a host without Python, NULL from instantiate and a log line that names what is wrong;
    the host lives on and says so (its exit code 3: the instantiation failed, nothing crashed)."""
    for fmi, source in ((2, fmus["WipObserver"]), (3, fmus3["WipObserver"])):
        fmu = tmp_path / f"{fmi}" / "WipObserver.fmu"
        fmu.parent.mkdir()
        _damaged(source, fmu, what)
        if fmi == 2:
            done = in_c_host(c_host, fmu, tmp_path / f"{fmi}x")
        else:
            done = in_c_host3(c_host3, fmu, tmp_path / f"{fmi}x", OUTPUTS["WipObserver"])
        assert done.returncode == 3, (fmi, done.returncode, done.stderr)
        lines = [line for line in done.stderr.splitlines() if line.startswith("log ") or "log:" in line]
        assert any(DAMAGES[what] in line for line in lines), (fmi, done.stderr)


# --- isolation ----------------------------------------------------------------------------------


def test_the_carried_interpreter_reads_no_variable_and_writes_nothing(c_host, fmus, tmp_path):
    """Python's variables and a user site all set to traps that would write a file or break the
    start: the value is unchanged, no trap ran, nothing was written in the FMU's folder."""
    traps = tmp_path / "traps"
    marker = tmp_path / "trap-ran"
    code = f"open({str(marker)!r}, 'w').write('ran')\n"
    user_site = traps / "user" / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"
    for folder in (traps / "path", user_site):
        folder.mkdir(parents=True)
        for module in ("sitecustomize", "usercustomize", "math", "json"):
            (folder / f"{module}.py").write_text(code)
    (traps / "startup.py").write_text(code)
    env = {
        "PYTHONPATH": str(traps / "path"),
        "PYTHONHOME": str(traps / "nowhere"),
        "PYTHONSTARTUP": str(traps / "startup.py"),
        "PYTHONUSERBASE": str(traps / "user"),
        "HOME": str(traps / "user"),
        "PYTHONWARNINGS": "error",
        "PYTHONDONTWRITEBYTECODE": "",
        "PYTHONPYCACHEPREFIX": str(traps / "cache"),
        "PYTHONHASHSEED": "not a number",  # read, this would stop the interpreter's start
    }
    folder = tmp_path / "fmu"
    done = in_c_host(c_host, fmus["WipPlant"], folder, env)
    assert done.returncode == 0, done.stderr
    assert float(done.stdout) == reference_value(fmus["WipPlant"])
    assert not marker.exists() and not (traps / "cache").exists()
    with zipfile.ZipFile(fmus["WipPlant"]) as archive:
        unpacked = {n for n in archive.namelist() if not n.endswith("/")}
    written = {str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file()}
    assert written == unpacked


# --- other Python FMUs in the same process --------------------------------------------------------

PLAIN = {
    2: """\
        from pythonfmu import Fmi2Causality, Fmi2Slave, Real
        import pythonfmu

        class Plain(Fmi2Slave):
            def __init__(self, **kwargs):
                super().__init__(**kwargs)
                self.y = 0.0
                self.register_variable(Real("y", causality=Fmi2Causality.output))

            def do_step(self, t, h):
                # 3 t at the end of the step, on its own pythonfmu; 1000 more on another's
                self.y = 3.0 * (t + h) + (0.0 if pythonfmu.__version__.endswith("+other") else 1000.0)
                return True
        """,
    3: """\
        from pythonfmu3 import Fmi3Causality, Fmi3Slave, Fmi3Variability, Float64
        import pythonfmu3

        class Plain(Fmi3Slave):
            def __init__(self, **kwargs):
                super().__init__(**kwargs)
                self.time = 0.0
                self.y = 0.0
                self.register_variable(
                    Float64("time", causality=Fmi3Causality.independent, variability=Fmi3Variability.continuous)
                )
                self.register_variable(Float64("y", causality=Fmi3Causality.output))

            def do_step(self, t, h):
                self.y = 3.0 * (t + h) + (0.0 if pythonfmu3.__version__.endswith("+other") else 1000.0)
                return True
        """,
}

#: a host process with fmpy only: a plain FMU and ours, in the order given
HOST = """\
import sys
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy import extract

def load(path, fmi):
    md = read_model_description(path)
    cls = FMU3Slave if fmi == 3 else FMU2Slave
    fmu = cls(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
              instanceName=path)
    fmu.instantiate()
    if fmi == 3:
        fmu.enterInitializationMode(startTime=0.0)
    else:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    refs = {v.name: v.valueReference for v in md.modelVariables}
    return fmu, refs

def value(fmu, fmi, ref):
    return (fmu.getFloat64 if fmi == 3 else fmu.getReal)([ref])[0]

fmi, order, plain_path, ours_path, output = int(sys.argv[1]), *sys.argv[2:6]
steps, h = int(sys.argv[6]), float(sys.argv[7])
loaded = {}
for which in order.split(","):
    path = plain_path if which == "plain" else ours_path
    loaded[which] = load(path, fmi)
for k in range(steps):
    for fmu, _ in loaded.values():
        fmu.doStep(k * h, h)
print(value(loaded["plain"][0], fmi, loaded["plain"][1]["y"]))
print(repr(value(loaded["ours"][0], fmi, loaded["ours"][1][output])))
"""


@pytest.fixture(scope="module")
def plain(tmp_path_factory: pytest.TempPathFactory) -> dict[int, Path]:
    """A plain pythonfmu FMU and a plain pythonfmu3 FMU, each built by its own exporter with its
    own binary and its own copy of that exporter's Python side, marked ``+other`` in its version."""
    root = tmp_path_factory.mktemp("plain")
    built = {}
    for fmi, package in ((2, "pythonfmu"), (3, "pythonfmu3")):
        from importlib import metadata

        other = root / f"site{fmi}"
        shutil.copytree(Path(metadata.distribution(package).locate_file(package)), other / package)
        version = other / package / "_version.py"
        version.write_text(re.sub(r'__version__ = "([^"]*)"', r'__version__ = "\1+other"', version.read_text()))
        script = root / f"plain{fmi}.py"
        script.write_text(textwrap.dedent(PLAIN[fmi]))
        out = root / f"out{fmi}"
        env = {**os.environ, "PYTHONPATH": str(other)}
        command = [sys.executable, "-m", package, "build", "-f", str(script), "-d", str(out)]
        subprocess.run(command, check=True, capture_output=True, env=env)
        built[fmi] = next(out.glob("*.fmu"))
    return built


@pytest.mark.parametrize("order", ["plain,ours", "ours,plain"])
@pytest.mark.parametrize("fmi", [2, 3])
def test_other_python_fmus_in_the_process_keep_their_pythonfmu_and_we_ours(plain, fmus, fmus3, fmi, order, tmp_path):
    """Each in a fresh fmpy process: the plain FMU computes on its own pythonfmu (it would add
    1000 on ours), ours gives the same bits as alone (it would run on theirs otherwise)."""
    ours = (fmus3 if fmi == 3 else fmus)["WipPlant"]
    steps, h = 20, 1e-3
    command = [
        sys.executable,
        "-c",
        HOST,
        str(fmi),
        order,
        str(plain[fmi]),
        str(ours),
        OUTPUTS["WipPlant"],
        str(steps),
        str(h),
    ]
    env = {**os.environ, "TMPDIR": str(tmp_path)}  # fmpy's extract() folders go with the test's
    done = subprocess.run(command, capture_output=True, text=True, timeout=300, cwd=plain[fmi].parent, env=env)
    assert done.returncode == 0, done.stderr[-3000:]
    theirs, own = (float(line) for line in done.stdout.split())
    assert theirs == pytest.approx(3.0 * steps * h, abs=1e-12)
    assert own == reference_value(ours)


def test_each_fmu_is_at_most_25_mb_and_says_it_needs_no_tool(fmus, fmus3):
    from fmpy import read_model_description

    for fmu in [*fmus.values(), *fmus3.values()]:
        assert fmu.stat().st_size <= LIMIT, (fmu, fmu.stat().st_size)
        description = read_model_description(str(fmu))
        for interface in (description.coSimulation, description.modelExchange):
            if interface is not None:
                assert interface.needsExecutionTool is False, fmu
        with zipfile.ZipFile(fmu) as archive:
            config = archive.read(RUNTIME_CONFIG).decode()
        assert "/root" not in config and str(Path.home()) not in config and sys.prefix not in config


def test_a_python_host_maps_no_second_libpython(fmus):
    """fmpy's simulate_fmu unpacks the whole FMU, the carried interpreter included, but the FMU runs
    on the host's interpreter: no libpython from the FMU's folder is mapped into the process."""
    code = (
        "import sys; from fmpy import simulate_fmu; "
        "simulate_fmu(sys.argv[1], stop_time=0.01, step_size=1e-3); "
        "print(open('/proc/self/maps').read())"
    )
    done = subprocess.run([sys.executable, "-c", code, str(fmus["WipPlant"])], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    mapped = {line.split()[-1] for line in done.stdout.splitlines() if "libpython" in line}
    assert not any(f"{FOLDER}/" in path for path in mapped), mapped
