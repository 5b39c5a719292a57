"""The Linux FMUs on an old glibc: no ELF file inside any of them (FMI 2.0, 3.0, the container;
x86_64 and AArch64) names a glibc symbol version newer than the one the build targets (2.17, as
readelf reads them), and each FMU runs, alone in a C host with every Python of this machine
hidden, on the C library of an older distribution than any the machine's compiler could target:
Ubuntu 18.04's glibc 2.27 (x86_64, older than RHEL 8's 2.28) run by its own loader, and Debian 11's
2.31 (AArch64) under qemu-user. Both C libraries are the distributions' own packages, pinned here
by their sha256."""

from __future__ import annotations

import re
import subprocess
import zipfile
from pathlib import Path

import pytest

from wip_fmu.native import source_build
from wip_fmu.native.interpreters import unpack_deb
from wip_fmu.native.platforms import PLATFORMS, PlatformUnavailableError, host_platform, zig, zig_environment
from wip_fmu.native.source_build import glibc

from .test_hosts import OUTPUTS, reference_value
from .test_platforms import QEMU, container, hosts, run_there  # noqa: F401 (fixtures)

pytestmark = pytest.mark.interop

#: each Linux platform's old C library: the package's address, its sha256, the glibc it is
OLD = {
    "x86_64-linux": (
        "http://archive.ubuntu.com/ubuntu/pool/main/g/glibc/libc6_2.27-3ubuntu1_amd64.deb",
        "1e1eb86fd646aa68f7144ec692b837b6b352d215880c6a2d0c92c19d36938427",
        "2.27",
    ),
    "aarch64-linux": (
        "http://deb.debian.org/debian/pool/main/g/glibc/libc6_2.31-13+deb11u11_arm64.deb",
        "baaa9aa184e2f21738c5819055e6740cc5b22f198e3f416e33f82b40ff6933d8",
        "2.31",
    ),
}
LINUX = [name for name in PLATFORMS if name.endswith("-linux")]
_VERSION = re.compile(r"Name: GLIBC_(\d+)\.(\d+)")


def _needed(data: bytes, folder: Path) -> set[tuple[int, int]]:
    """The GLIBC_ symbol versions that an ELF file needs, as binutils' readelf lists them."""
    path = folder / "elf"
    path.write_bytes(data)
    done = subprocess.run(["readelf", "--version-info", "--wide", str(path)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return {(int(m[1]), int(m[2])) for m in _VERSION.finditer(done.stdout)}


@pytest.mark.slow
def test_no_elf_in_any_linux_fmu_needs_a_newer_glibc_than_the_target(fmus, fmus3, container, tmp_path):  # noqa: F811
    """Every ELF member of every FMU of both versions and of the container FMU: the newest GLIBC_
    version it needs is at most the target's; the runtimes and the carried libpython were checked."""
    newest: dict[str, tuple[int, int]] = {}
    for fmu in [*fmus.values(), *fmus3.values(), container]:
        with zipfile.ZipFile(fmu) as archive:
            for name in archive.namelist():
                data = archive.read(name)
                if data[:4] != b"\x7fELF":
                    continue
                versions = _needed(data, tmp_path)
                kind = "libpython" if "libpython" in name else "binary" if name.startswith("binaries/") else "module"
                newest[kind] = max(newest.get(kind, (0, 0)), *versions, (0, 0))
                assert max(versions, default=(0, 0)) <= glibc(), (fmu.name, name, sorted(versions)[-1])
            config = (
                archive.read("resources/runtime.txt").decode() if "resources/runtime.txt" in archive.namelist() else ""
            )
        for platform in LINUX:
            if f"{platform}:glibc=" in config:
                assert f"{platform}:glibc={glibc()[0]}.{glibc()[1]}\n" in config, (fmu.name, platform)
    assert set(newest) == {"libpython", "binary", "module"}, newest
    assert all(found >= (2, 2) for found in newest.values()), newest  # readelf did read them


@pytest.fixture(scope="module")
def old_root(tmp_path_factory: pytest.TempPathFactory):
    """platform -> the folder of its old C library, unpacked from the pinned package."""
    made: dict[str, Path] = {}

    def get(platform: str) -> Path:
        if platform not in made:
            url, sha256, _ = OLD[platform]
            package = tmp_path_factory.mktemp(f"old-glibc-deb-{platform}") / "libc6.deb"
            try:
                source_build._download(url, package, sha256, "the old C library")
            except PlatformUnavailableError as why:
                if "is not the pinned file" in str(why):
                    raise  # served, but not the pinned package: a failure, not a skip
                pytest.skip(str(why))
            data = package.read_bytes()
            root = tmp_path_factory.mktemp(f"old-glibc-{platform}")
            unpack_deb(data, root)
            made[platform] = root
        return made[platform]

    return get


def _loader(root: Path, platform: str) -> Path:
    return next((root / "lib" / f"{platform.split('-')[0]}-linux-gnu").glob("ld-2.*.so"))


def old_runner(old_root, platform: str):
    """How a program of ``platform`` runs on its old C library: (command prefix, environment, path)."""
    root = old_root(platform)
    libraries = root / "lib" / f"{platform.split('-')[0]}-linux-gnu"
    if platform == host_platform().name:  # type: ignore[union-attr]
        # the old loader runs the program, and finds every library (the FMU's dlopen's too) in the old root only
        return [str(_loader(root, platform)), "--library-path", str(libraries)], {"PATH": "/usr/bin:/bin"}, str
    if QEMU is None:
        pytest.skip("no qemu-user-static to run the AArch64 binaries")
    interpreter = root / "lib" / "ld-linux-aarch64.so.1"
    if not interpreter.exists():
        interpreter.symlink_to(_loader(root, platform).relative_to(root / "lib"))
    return [QEMU, "-L", str(root)], {"PATH": "/usr/bin:/bin"}, str


@pytest.mark.slow
@pytest.mark.parametrize("platform", LINUX)
def test_the_old_c_library_is_the_one_that_runs(old_root, tmp_path, platform):
    """The control: the old root refuses the same C host built for glibc 2.34 (where dlopen moved
    into libc), naming the version it lacks, and runs it built for the FMUs' target."""
    source = Path(__file__).parent / "native" / "c_host.c"
    prefix, env, _ = old_runner(old_root, platform)
    for version, runs in (("2.34", False), (f"{glibc()[0]}.{glibc()[1]}", True)):
        program = tmp_path / f"c_host-{version}"
        target = f"{platform.split('-')[0]}-linux-gnu.{version}"
        command = [*zig(), "-target", target, "-O1", "-o", str(program), str(source), "-ldl", "-lpthread"]
        subprocess.run(command, check=True, capture_output=True, env=zig_environment())
        done = subprocess.run([*prefix, str(program)], capture_output=True, text=True, env=env, timeout=120)
        if runs:  # with no arguments its main returns 64: it started
            assert done.returncode == 64, (version, done.returncode, done.stderr)
        else:
            assert done.returncode != 0 and "GLIBC_2.34' not found" in done.stderr, (version, done.stderr)


@pytest.mark.slow
@pytest.mark.parametrize("platform", LINUX)
@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("name", list(OUTPUTS))
def test_each_fmu_runs_on_an_old_glibc(fmus, fmus3, old_root, hosts, hidden, tmp_path, platform, fmi, name):  # noqa: F811
    """Each FMU, FMI 2.0 and 3.0, in the C host of the platform (built for glibc 2.17) on the old
    C library, every Python of this machine hidden: the FMU's value here, to 1e-9."""
    fmu = (fmus if fmi == 2 else fmus3)[name]

    def runner(_: str):
        return old_runner(old_root, platform)

    done = run_there(runner, hosts, platform, fmi, fmu, tmp_path / "unpacked", hidden)
    assert done.returncode == 0, (done.returncode, done.stdout, done.stderr[-3000:])
    assert abs(float(done.stdout.split()[-1]) - reference_value(fmus[name])) <= 1e-9
