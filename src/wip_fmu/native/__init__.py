"""The FMUs' binary: wip-fmu's FMI runtimes for pythonfmu slaves (``fmi2_runtime.c``) and
pythonfmu3 slaves (``fmi3_runtime.c``), each compiled against the FMI standard's own headers
(those fmpy ships in its ``c-code`` folder) and linked with the translation units both share:
the Python loader (``python_loader.c``), the calls into the slave (``python_slave.c``), the
one-call exchange of its Real values (``exchange.c``) and the
start of the interpreter an FMU carries (``carried_python.c``, see ``carried.py``).

A runtime is compiled when the FMUs are built, with the C compiler of ``$CC`` (else ``cc``) and
the building Python's headers, and kept in the user's cache for the next build (``cache.py``); it
finds its Python at run time (see the header of ``fmi2_runtime.c``).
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


#: each FMI version's runtime
RUNTIMES = {2: HERE / "fmi2_runtime.c", 3: HERE / "fmi3_runtime.c"}
#: the translation units both link (carried_python.c on the building Python's headers)
SHARED = (HERE / "python_loader.c", HERE / "python_slave.c", HERE / "exchange.c", HERE / "carried_python.c")
#: the headers of our own that they include
HEADERS = (HERE / "python_loader.h", HERE / "python_slave.h", HERE / "exchange.h", HERE / "carried_python.h")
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
SOURCES = (*RUNTIMES.values(), *SHARED, *HEADERS, *(standard_headers() / n for v in (2, 3) for n in STANDARD[v]))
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


def compile_runtime(fmi: int = 2, flags: tuple[str, ...] = FLAGS) -> bytes:
    """The shared library of FMI version ``fmi``'s runtime for this platform (x86_64 Linux),
    compiled once per content of its sources, headers, flags, compiler and Python (the cache of
    :mod:`.cache`: a build where only the models changed compiles nothing)."""
    from .cache import compiled

    source = RUNTIMES[fmi]
    # the sources are compiled from fixed relative names, so that the binary does not depend on paths
    sources = [source, *SHARED, *HEADERS, *(standard_headers() / name for name in STANDARD[fmi])]
    units = [source.name, *(path.name for path in SHARED)]
    include = python_headers()
    command = [*compiler(), *FLAGS, *flags, "-I.", f"-I{include}", "-o", "runtime.so", *units, "-ldl", "-lpthread"]
    python = b"".join(
        (include / name).read_bytes() for name in ("patchlevel.h", "pyconfig.h") if (include / name).is_file()
    )
    return compiled(f"runtime{fmi}", command, sources, "runtime.so", python).read_bytes()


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
