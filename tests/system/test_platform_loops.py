"""The paper's closed loop in FMPy inside another platform's CPython: the Windows CPython (the
embeddable distribution the FMUs carry) under wine, and Debian's arm64 CPython under qemu-user,
each running examples/plain_fmpy_loop.py on the FMUs' binaries of that platform, against the same
script on this machine: 1 ms over 2 s, theta_b at every step."""

from __future__ import annotations

import csv
import math
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from wip_fmu.native.interpreters import apt_download, interpreter, unpack_deb

pytestmark = [pytest.mark.interop, pytest.mark.slow]

ROOT = Path(__file__).parents[2]
LOOP = ROOT / "examples" / "plain_fmpy_loop.py"
WINE = Path("/usr/lib/wine/wine64")
QEMU = shutil.which("qemu-aarch64-static") or shutil.which("qemu-aarch64")
#: FMPy and what it imports, as the other platforms' wheels of the package index; numpy 1.x on
#: Windows: numpy 2's win_amd64 wheels call a ucrtbase function wine 8.0 lacks (crealf)
WHEELS = ("numpy==1.26.4", "lxml==6.2.1", "attrs==26.1.0", "fmpy==0.3.32")
#: Debian's arm64 CPython (its executable, its whole standard library) and what it loads
ARM_PACKAGES = (
    "libc6", "libgcc-s1", "libstdc++6", "python3.11-minimal", "libpython3.11-minimal", "libpython3.11-stdlib",
    "libexpat1", "zlib1g", "libffi8", "libuuid1", "libbz2-1.0", "liblzma5",
)  # fmt: skip
STEP, STOP = 1e-3, 2.0


def _wheels(platform_tag: str, folder: Path) -> Path:
    """The WHEELS for ``platform_tag`` unpacked into ``folder``/site-packages."""
    wheels, site = folder / "wheels", folder / "site-packages"
    command = [sys.executable, "-m", "pip", "download", "--quiet", "--no-deps", "--only-binary=:all:"]
    command += ["--platform", platform_tag, "--python-version", "3.11", "-d", str(wheels), *WHEELS]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"the {platform_tag} wheels of FMPy cannot be had: {done.stderr.strip().splitlines()[-1:]}")
    for wheel in sorted(wheels.glob("*.whl")):
        zipfile.ZipFile(wheel).extractall(site)
    return site


def _trace(path: Path) -> list[float]:
    with path.open() as file:
        return [float(row["theta_b"]) for row in csv.DictReader(file)]


@pytest.fixture(scope="module")
def here(fmus, tmp_path_factory) -> list[float]:
    """The loop on this machine: theta_b at every step."""
    out = tmp_path_factory.mktemp("here") / "theta_b.csv"
    command = [sys.executable, str(LOOP), "--fmus", str(fmus["WipPlant"].parent), "--step", str(STEP)]
    done = subprocess.run([*command, "--stop", str(STOP), "--csv", str(out)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return _trace(out)


def _compare(there: list[float], here: list[float]) -> None:
    assert len(there) == len(here) == round(STOP / STEP)
    assert max(abs(a - b) for a, b in zip(there, here, strict=True)) <= 1e-9
    # no fall: off the ground all along (|theta_b| < pi/2), back upright at the end
    assert max(abs(a) for a in there) < math.pi / 2 and abs(there[-1]) < 1e-2


@pytest.fixture(scope="module")
def windows_python(tmp_path_factory) -> tuple[list[str], dict[str, str], object]:
    """The Windows CPython with FMPy under wine: (command, environment, how a path is written there)."""
    if not WINE.is_file():
        pytest.skip("no wine64 (apt-get install wine64)")
    folder = tmp_path_factory.mktemp("windows")
    python = folder / "python"
    shutil.copytree(interpreter("x86_64-windows"), python)
    _wheels("win_amd64", python)
    # the embeddable distribution's own way to its module search path: its ._pth file
    (python / "python311._pth").write_text("python311.zip\n.\nsite-packages\n")
    env = {"PATH": "/usr/bin:/bin", "WINEPREFIX": str(folder / "prefix"), "WINEDEBUG": "-all"}
    return [str(WINE), str(python / "python.exe")], env, lambda path: f"Z:{path}"


@pytest.fixture(scope="module")
def arm_python(tmp_path_factory) -> tuple[list[str], dict[str, str], object]:
    """Debian's arm64 CPython with FMPy under qemu-user, the same."""
    if QEMU is None:
        pytest.skip("no qemu-user-static")
    folder = tmp_path_factory.mktemp("arm")
    root = folder / "sysroot"
    for deb in apt_download(list(ARM_PACKAGES), "arm64", folder, "the arm64 CPython's packages"):
        unpack_deb(deb.read_bytes(), root)
    site = _wheels("manylinux2014_aarch64", root)
    # qemu-user looks up every absolute path in the sysroot first: the arm64 python3.11 finds its
    # standard library there, and nothing of this machine's Pythons
    env = {"PATH": "/usr/bin:/bin", "PYTHONPATH": f"/{site.relative_to(root)}"}
    return [QEMU, "-L", str(root), str(root / "usr/bin/python3.11")], env, str


PYTHONS = ["windows_python", "arm_python"]


@pytest.mark.parametrize("python", PYTHONS)
def test_the_loop_in_fmpy_in_that_platforms_cpython(fmus, here, tmp_path, request, python):
    command, env, local = request.getfixturevalue(python)
    out = tmp_path / "theta_b.csv"
    command = [*command, local(LOOP), "--fmus", local(fmus["WipPlant"].parent), "--step", str(STEP)]
    # wine's CPython wants pipes for its standard streams (capture_output gives them)
    done = subprocess.run([*command, "--stop", str(STOP), "--csv", local(out)], capture_output=True, text=True,
                          env=env, timeout=600)  # fmt: skip
    assert done.returncode == 0, (done.stdout, done.stderr)
    _compare(_trace(out), here)


@pytest.mark.parametrize("python", PYTHONS)
def test_there_the_fmu_runs_on_the_hosts_interpreter(fmus3, request, python):
    """The runtime finds the host's Python in the process (on Windows among its modules), and the
    slave's bundled code is imported into it: the carried interpreter is not started. (The FMI 3.0
    plant, which FMPy finds in binaries/aarch64-linux by itself.)"""
    command, env, local = request.getfixturevalue(python)
    code = (
        "import sys; from fmpy import simulate_fmu; "
        f"simulate_fmu({local(fmus3['WipPlant'])!r}, stop_time=0.01, output_interval=1e-3); "
        "print(sorted({m.split('.')[0] for m in sys.modules if m.startswith('wipfmu')}))"
    )
    done = subprocess.run([*command, "-c", code], capture_output=True, text=True, env=env, timeout=600)
    assert done.returncode == 0, done.stderr
    assert "wipfmu_pythonfmu3_" in done.stdout.splitlines()[-1], done.stdout
