"""The platforms the FMUs carry binaries for: the one table of their names, folders and compilers.

Every platform is compiled with zig (the ``ziglang`` wheel, pinned in ``pins.toml`` and checked by
its digest: ``wip-fmu[platforms]`` installs it), Linux for the old glibc its target names; the
building machine's own with its C compiler (``$CC`` or ``cc``) only where zig is not installed
(:func:`cross_compiled`). A platform whose compiler or
interpreter cannot be had is left out of a plain build with one line saying why
(:func:`available`), and stops a build that asked for it (:class:`PlatformUnavailableError`).
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import platform as _machine
import sys
import tomllib
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from . import NativeBuildError

HERE = Path(__file__).parent
PINS = HERE / "pins.toml"


class PlatformUnavailableError(NativeBuildError):
    """A platform's compiler or interpreter cannot be had on this machine."""


@dataclass(frozen=True)
class Platform:
    """One platform: ``name`` as FMI 3.0 names its binaries folder, ``fmi2`` the folder an FMI 2.0
    FMU holds its binary in, ``suffix`` the shared library's, ``layer`` the runtime's unit of
    platform.h for it, ``target`` zig's target (the glibc it links against for Linux), ``libraries``
    what the runtime links."""

    name: str
    fmi2: str
    suffix: str
    layer: str
    target: str
    libraries: tuple[str, ...]

    def binary(self, fmi: int, identifier: str) -> str:
        """The archive path of model ``identifier``'s binary in an FMU of FMI version ``fmi``."""
        return f"binaries/{self.fmi2 if fmi == 2 else self.name}/{identifier}{self.suffix}"


#: FMI 2.0 names win64 and linux64 and no folder for 64-bit Arm: its binary goes where the FMI 3.0
#: name puts it (aarch64-linux), which an FMI 2.0 importer on Arm is pointed at (FMPy's
#: libraryPath; docs/platforms.md says what each importer looks for)
PLATFORMS = {
    p.name: p
    for p in (
        Platform("x86_64-linux", "linux64", ".so", "platform_posix.c", "x86_64-linux-gnu.2.17", ("-ldl", "-lpthread")),
        Platform("x86_64-windows", "win64", ".dll", "platform_windows.c", "x86_64-windows-gnu", ()),
        Platform(
            "aarch64-linux", "aarch64-linux", ".so", "platform_posix.c", "aarch64-linux-gnu.2.17", ("-ldl", "-lpthread")
        ),
    )
}


def host_platform() -> Platform | None:
    """This machine's platform, when it is one of :data:`PLATFORMS`."""
    machine = {"amd64": "x86_64", "arm64": "aarch64"}.get(_machine.machine().lower(), _machine.machine().lower())
    system = {"win32": "windows", "linux": "linux"}.get(sys.platform, sys.platform)
    return PLATFORMS.get(f"{machine}-{system}")


def is_host(platform: Platform) -> bool:
    return platform == host_platform()


@cache
def pins() -> dict:
    """``pins.toml``: what each cross build takes from the registries, by version and digest."""
    return tomllib.loads(PINS.read_text())


def zig() -> list[str]:
    """The zig C compiler command (``zig cc``), checked against its pinned digest;
    PlatformUnavailableError when ziglang is not installed or is not the pinned build."""
    pin = pins()["zig"]
    spec = importlib.util.find_spec(pin["package"])
    if spec is None or spec.origin is None:
        raise PlatformUnavailableError(
            f"its compiler, zig, is not installed (pip install 'wip-fmu[platforms]', "
            f"which pins {pin['package']}=={pin['version']})"
        )
    executable = Path(spec.origin).parent / ("zig.exe" if os.name == "nt" else "zig")
    if _sha256(executable) != pin["sha256"]:
        raise PlatformUnavailableError(
            f"its compiler {executable} is not the pinned {pin['package']} {pin['version']} (sha256 differs: "
            f"pip install '{pin['package']}=={pin['version']}')"
        )
    return [str(executable), "cc"]


def cross_compiled(platform: Platform) -> bool:
    """Whether zig compiles ``platform``'s binaries: every platform but the building machine's, and
    the building machine's Linux too when the pinned zig is installed, for the old glibc that its
    target names (the machine's compiler links against the machine's glibc)."""
    if not is_host(platform):
        return True
    if platform.layer != "platform_posix.c":
        return False
    try:
        zig()
    except PlatformUnavailableError:
        return False
    return True


def compiler_command(platform: Platform) -> list[str]:
    """The C compiler for ``platform``: zig where :func:`cross_compiled`, else the machine's."""
    from . import compiler

    if not cross_compiled(platform):
        return compiler()
    return [*zig(), "-target", platform.target]


def zig_environment() -> dict[str, str]:
    """zig's caches in the user's cache (the first Windows build compiles mingw-w64's C library once)."""
    from ..files import user_cache_folder

    folder = str(user_cache_folder("build", "zig"))
    return {**os.environ, "ZIG_GLOBAL_CACHE_DIR": folder, "ZIG_LOCAL_CACHE_DIR": folder}


def parse(names: list[str]) -> list[Platform]:
    """The platforms named (``all``: every one); NativeBuildError for a name it does not know."""
    chosen = []
    for name in names:
        if name == "all":
            chosen += [p for p in PLATFORMS.values() if p not in chosen]
        elif name in PLATFORMS:
            chosen += [PLATFORMS[name]] if PLATFORMS[name] not in chosen else []
        else:
            raise NativeBuildError(f"platform '{name}': the FMUs are built for {', '.join(PLATFORMS)} (or all)")
    return chosen


@cache
def _sha256(path: Path) -> str | None:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return None


def platforms_in(names: list[str]) -> list[str]:
    """The platforms whose binary an FMU with these archive entry ``names`` holds (FMI 2.0 or 3.0)."""
    return [
        p.name
        for p in PLATFORMS.values()
        if any(n.startswith((f"binaries/{p.fmi2}/", f"binaries/{p.name}/")) for n in names)
    ]
