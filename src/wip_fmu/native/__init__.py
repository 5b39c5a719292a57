"""The FMUs' binary: wip-fmu's FMI runtimes for pythonfmu slaves (``fmi2_runtime.c``) and
pythonfmu3 slaves (``fmi3_runtime.c``), which share the Python loader (``python_loader.h``) and the
calls into the slave (``python_slave.h``).

A runtime is compiled when the FMUs are built, once per build, with the C compiler of ``$CC``
(else ``cc``), and it finds its Python at run time (see the header of ``fmi2_runtime.c``):
``libpython_candidates`` is what the build writes as the ``libpython=`` lines of
``resources/runtime.txt``.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

HERE = Path(__file__).parent
#: each FMI version's runtime
RUNTIMES = {2: HERE / "fmi2_runtime.c", 3: HERE / "fmi3_runtime.c"}
#: the headers both include
HEADERS = (HERE / "python_loader.h", HERE / "python_slave.h")
#: every source of the runtimes (a change of any makes the built FMUs stale)
SOURCES = (*RUNTIMES.values(), *HEADERS)
#: the Python versions whose libpython the runtime may load (the bundled code needs 3.11)
PYTHONS = ((3, 13), (3, 12), (3, 11))
FLAGS = ("-shared", "-fPIC", "-O2", "-fvisibility=hidden", "-std=c11", "-Wall", "-Wno-format-truncation")


class NativeBuildError(RuntimeError):
    """The runtime could not be compiled: no C compiler, or it failed."""


def compiler() -> list[str]:
    """The C compiler command: ``$CC`` or ``cc``."""
    command = shlex.split(os.environ.get("CC", "")) or ["cc"]
    if shutil.which(command[0]) is None:
        raise NativeBuildError(
            f"building the FMUs needs a C compiler for their runtime: '{command[0]}' not found (install gcc, or set CC)"
        )
    return command


def compile_runtime(fmi: int = 2) -> bytes:
    """The shared library of FMI version ``fmi``'s runtime for this platform (x86_64 Linux)."""
    source = RUNTIMES[fmi]
    with tempfile.TemporaryDirectory(prefix="wipfmu_runtime_") as tmp:
        target = Path(tmp) / "runtime.so"
        # the sources are compiled from fixed relative names, so that the binary does not depend on paths
        for path in (source, *HEADERS):
            shutil.copyfile(path, Path(tmp) / path.name)
        command = [*compiler(), *FLAGS, "-o", str(target.name), source.name, "-ldl", "-lpthread"]
        done = subprocess.run(command, cwd=tmp, capture_output=True, text=True)
        if done.returncode != 0:
            raise NativeBuildError(f"compiling {source.name} failed ({shlex.join(command)}):\n{done.stderr.strip()}")
        return target.read_bytes()


def libpython_candidates() -> list[str]:
    """Where the runtime looks for a libpython when its host has no Python: the building
    interpreter's own library first (the code was built and tested there), then the sonames of
    the supported versions on the loader's search path, newest first."""
    own = f"libpython{sys.version_info.major}.{sys.version_info.minor}.so.1.0"
    lines = []
    libdir = sysconfig.get_config_var("LIBDIR")
    if libdir and (Path(libdir) / own).is_file():
        lines.append(str(Path(libdir) / own))
    lines.append(own)
    lines += [name for major, minor in PYTHONS if (name := f"libpython{major}.{minor}.so.1.0") != own]
    return lines
