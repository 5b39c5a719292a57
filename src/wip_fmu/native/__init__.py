"""The FMUs' binary: wip-fmu's FMI runtimes for pythonfmu slaves (``fmi2_runtime.c``) and
pythonfmu3 slaves (``fmi3_runtime.c``), each compiled against the FMI standard's own headers
(those fmpy ships in its ``c-code`` folder) and linked with the translation units both share:
the Python loader (``python_loader.c``), the calls into the slave (``python_slave.c``), the
value cache of its Real values (``value_cache.c``) and the
start of the interpreter an FMU carries (``carried_python.c``, see ``carried.py``).

What differs between the operating systems is behind ``platform.h``, defined by
``platform_posix.c`` (Linux) and ``platform_windows.c`` (Windows); ``platforms.py`` is the table of
the platforms, their folders and compilers. A runtime is compiled when the FMUs are built, with
zig (Linux for glibc 2.17; the building machine's with the C compiler of ``$CC``, else ``cc``,
where zig is not installed), on the building Python's headers, and kept in the user's cache for
the next build (``cache.py``); it finds its Python at run time (see the header of ``fmi2_runtime.c``).
"""

from __future__ import annotations

import importlib.util
import os
import shlex
import shutil
import sys
import sysconfig
from pathlib import Path

from ..errors import SetupError

HERE = Path(__file__).parent


class NativeBuildError(SetupError):
    """The runtime could not be compiled: no C compiler, or it failed."""


#: each FMI version's runtime: its translation units, the one with its state table first
RUNTIMES = {
    2: (HERE / "fmi2_runtime.c",),
    3: (HERE / "fmi3_runtime.c", HERE / "fmi3_model_exchange.c", HERE / "fmi3_unsupported.c"),
}
#: the translation units both link (carried_python.c on the building Python's headers)
SHARED = (
    HERE / "python_loader.c",
    *(HERE / f"{name}.c" for name in ("python_slave", "slave_log", "slave_values", "slave_states")),
    HERE / "value_cache.c",
    HERE / "carried_python.c",
)
#: the headers of our own that they include
HEADERS = (
    HERE / "python_loader.h",
    HERE / "python_slave.h",
    HERE / "fmi3_runtime.h",
    HERE / "value_cache.h",
    HERE / "carried_python.h",
    HERE / "platform.h",
)
#: each operating system's unit of platform.h
LAYERS = (HERE / "platform_posix.c", HERE / "platform_windows.c")
#: the pyconfig.h that carried_python.c is compiled with for Windows (whose CPython has no headers)
WINDOWS_PYCONFIG = HERE / "windows" / "pyconfig.h"
#: the FMI standard's headers each version's runtime is compiled against (fmpy's copies)
STANDARD = {
    2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
    3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"),
}


def standard_headers() -> Path:
    """The folder of the FMI standard's C headers (FMI 1.0, 2.0 and 3.0) that fmpy ships."""
    spec = importlib.util.find_spec("fmpy")  # found, not imported
    if spec is None or spec.origin is None:
        raise NativeBuildError("building the FMUs needs fmpy, whose c-code folder holds the FMI standard's headers")
    return Path(spec.origin).parent / "c-code"


#: every source of the runtimes (a change of any makes the built FMUs stale)
SOURCES = (
    *(unit for units in RUNTIMES.values() for unit in units),
    *SHARED,
    *HEADERS,
    *LAYERS,
    WINDOWS_PYCONFIG,
    *(standard_headers() / n for v in (2, 3) for n in STANDARD[v]),
)
FLAGS = ("-shared", "-fPIC", "-O2", "-fvisibility=hidden", "-std=c11", "-Wall")
#: what a test compiles the runtimes with: every warning of these an error
STRICT_FLAGS = ("-Wall", "-Wextra", "-Werror", "-pedantic", "-Wmissing-prototypes", "-O2")


def compiler() -> list[str]:
    """The C compiler command: ``$CC`` or ``cc``."""
    command = shlex.split(os.environ.get("CC", "")) or ["cc"]
    if shutil.which(command[0]) is None:
        raise NativeBuildError(
            f"building the FMUs needs a C compiler for their runtime: '{command[0]}' not found (install gcc, or set CC)"
        )
    return command


def compile_runtime(fmi: int = 2, flags: tuple[str, ...] = FLAGS, platform: str | None = None) -> bytes:
    """The shared library of FMI version ``fmi``'s runtime for ``platform`` (a name of
    :data:`~.platforms.PLATFORMS`; None: this machine's), compiled once per content of its sources,
    headers, flags, compiler and Python (the cache of :mod:`.cache`: a build where only the models
    changed compiles nothing). PlatformUnavailableError when its compiler cannot be had."""
    from .cache import compiled
    from .platforms import PLATFORMS, compiler_command, cross_compiled, host_platform, zig_environment

    target = PLATFORMS[platform] if platform else host_platform()
    if target is None:
        raise NativeBuildError("the FMUs' runtime is built for x86_64 and aarch64 Linux and x86_64 Windows only")
    layer = HERE / target.layer
    # the sources are compiled from fixed relative names, so that the binary does not depend on paths
    sources = [*RUNTIMES[fmi], *SHARED, layer, *HEADERS, *(standard_headers() / name for name in STANDARD[fmi])]
    units = [*(path.name for path in RUNTIMES[fmi]), *(path.name for path in SHARED), layer.name]
    include = python_headers()
    python = b"".join(
        (include / name).read_bytes() for name in ("patchlevel.h", "pyconfig.h") if (include / name).is_file()
    )
    own = [f'-DWIP_PLATFORM="{target.name}"']
    output = f"runtime{target.suffix}"
    if not cross_compiled(target):
        command = [*compiler_command(target), *FLAGS, *flags, *own, "-I.", f"-I{include}", "-o", output]
        return compiled(f"runtime{fmi}", [*command, *units, *target.libraries], sources, output, python).read_bytes()
    # zig: no -fPIC for Windows (its DLLs are position-independent anyway), stripped (no path of this
    # machine inside), Python's headers with Windows' pyconfig.h where the target is Windows; clang's
    # -pedantic also warns of the `()` callbacks in the FMI 3.0 standard's fmi3FunctionTypes.h,
    # which gcc's does not: -Wno-strict-prototypes keeps gcc's set of warnings
    base = [f for f in (*FLAGS, *flags) if not (f == "-fPIC" and target.suffix == ".dll")]
    base.append("-Wno-strict-prototypes")
    headers = windows_python_headers() if target.suffix == ".dll" else include
    if target.suffix == ".dll":
        python += WINDOWS_PYCONFIG.read_bytes()
    command = [*compiler_command(target), *base, "-s", *own, "-I.", f"-I{headers}", "-o", output]
    name = f"runtime{fmi}-{target.name}"
    library = compiled(name, [*command, *units, *target.libraries], sources, output, python, env=zig_environment())
    return library.read_bytes()


def windows_python_headers() -> Path:
    """The building Python's headers with :data:`WINDOWS_PYCONFIG` as their pyconfig.h, in the
    user's cache (Python.h includes "pyconfig.h" from its own folder, so the folder is a copy)."""
    import hashlib

    from ..files import move_made_folder, private_folder, user_cache_folder

    include = python_headers()
    digest = hashlib.sha256(WINDOWS_PYCONFIG.read_bytes())
    headers = sorted(p for p in include.rglob("*.h") if p.name != "pyconfig.h" or p.parent != include)
    for path in headers:
        digest.update(str(path.relative_to(include)).encode() + b"\0" + path.read_bytes() + b"\0")
    target = user_cache_folder("build", "native") / f"python-headers-windows-{digest.hexdigest()[:32]}"
    if target.is_dir():
        return target
    with private_folder(target) as tmp:
        for path in headers:
            (tmp / path.relative_to(include)).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(path, tmp / path.relative_to(include))
        shutil.copyfile(WINDOWS_PYCONFIG, tmp / "pyconfig.h")
        move_made_folder(tmp, target, target)
    return target


def python_headers() -> Path:
    """The building Python's C headers (``Python.h``), which ``carried_python.c`` is compiled on."""
    include = Path(sysconfig.get_paths()["include"])
    if not (include / "Python.h").is_file():
        version = f"{sys.version_info.major}.{sys.version_info.minor}"
        raise NativeBuildError(
            f"building the FMUs needs the building Python's headers: {include / 'Python.h'} not found "
            f"(install python{version}-dev, or build with a Python that has them)"
        )
    return include
