"""The files of each platform's carried interpreter (``carried.py`` says what an FMU carries and
why): the CPython built from source, the building Python's own, Debian's for another Linux
machine, or the Windows embeddable distribution; each with the standard-library modules and the
extension modules the slaves import, and the libraries those need."""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

from . import NativeBuildError
from .carried import (
    LIBPYTHON,
    TRIPLETS,
    VERSION,
    Probe,
    compiled_tree,
    folder,
    glibc_needed,
    isolated,
    libpython,
    stdlib_archive,
    stripped,
)
from .carry_probe import GLIBC as GLIBC_LIBRARIES
from .source_build import ready

#: a shared library's file name (ELF soname, Windows DLL) as it stands in another binary's imports
_SONAME = re.compile(rb"(lib[A-Za-z0-9_+.-]*?\.so\.\d+)\0")
_DLL = re.compile(rb"([A-Za-z0-9_.+-]+\.dll)\0", re.IGNORECASE)


def platform_files(platform: str, probe: Probe, runtime: bytes) -> tuple[dict[str, bytes], tuple[int, int] | None]:
    """``platform``'s carried files (path under resources/ -> content) and the glibc they and
    ``runtime`` need (None: not a glibc platform)."""
    from .platforms import PLATFORMS, is_host

    if platform.endswith("-windows"):
        return _windows_files(platform, probe), None
    source = ready(platform)
    if source is not None:
        files = _source_files(platform, probe, source)
    elif is_host(PLATFORMS[platform]):
        files = _host_files(platform, probe)
    else:
        files = _debian_files(platform, probe)
    elf = [runtime, *(data for name, data in files.items() if not name.endswith(".zip"))]
    return files, glibc_needed(elf)


def _host_files(platform: str, probe: Probe) -> dict[str, bytes]:
    """The building Python's own libpython, the probed modules and libraries, stripped."""
    home = folder(platform)
    files = {f"{home}/stdlib.zip": stdlib_archive(probe.stdlib), f"{home}/{LIBPYTHON}": stripped(libpython())}
    for extension in probe.extensions:
        files[f"{home}/lib-dynload/{extension.name}"] = stripped(extension)
    for library in probe.libraries:
        files[f"{home}/lib/{library.name}"] = stripped(library)
    return files


def _source_files(platform: str, probe: Probe, root: Path) -> dict[str, bytes]:
    """The interpreter built from source for ``platform`` (``source_build.py``, in ``root``): its
    libpython, the probed modules compiled from its standard library's sources and its extension
    modules of the probed names (libffi, libuuid and expat are inside the modules that use them)."""
    home = folder(platform)
    files = {f"{home}/{LIBPYTHON}": (root / LIBPYTHON).read_bytes()}
    files[f"{home}/stdlib.zip"] = _compiled_stdlib(platform, probe, root / "Lib")
    files.update(_extension_files(platform, probe, root / "lib-dynload", files[f"{home}/{LIBPYTHON}"]))
    return files


def _debian_files(platform: str, probe: Probe) -> dict[str, bytes]:
    """Debian's libpython of ``platform`` (already stripped), the probed modules compiled from its
    standard library's sources, its extension modules of the probed names (those not built into its
    libpython) and the libraries they all need that glibc does not provide."""
    from .interpreters import interpreter

    root = interpreter(platform)
    triplet = TRIPLETS[platform]
    stdlib = root / "usr" / "lib" / f"python{VERSION}"
    library = (root / "usr" / "lib" / triplet / LIBPYTHON).resolve()
    home = folder(platform)
    files = {f"{home}/{LIBPYTHON}": library.read_bytes()}
    files[f"{home}/stdlib.zip"] = _compiled_stdlib(platform, probe, stdlib)
    files.update(_extension_files(platform, probe, stdlib / "lib-dynload", files[f"{home}/{LIBPYTHON}"]))
    folders = [root / "lib" / triplet, root / "usr" / "lib" / triplet]
    needed = _needed_libraries(list(files.values()), folders, _SONAME, GLIBC_LIBRARIES + ("libpython",))
    files.update({f"{home}/lib/{name}": data for name, data in needed.items()})
    return files


def _compiled_stdlib(platform: str, probe: Probe, stdlib: Path) -> bytes:
    """The stdlib.zip of the probed modules, compiled from ``platform``'s standard library's sources
    in ``stdlib``."""
    triplet = TRIPLETS[platform]
    # the modules of sysconfig's data are named by the platform: the target's own stands in for the host's
    sources = []
    for name in sorted(probe.stdlib):
        source = name[: -len("c")]
        if source.startswith("_sysconfigdata_"):
            source = next((p.name for p in sorted(stdlib.glob(f"_sysconfigdata_*{triplet}*.py"))), source)
        if not (stdlib / source).is_file():
            raise NativeBuildError(f"{platform}'s standard library ({stdlib}) has no {source}, which the slaves import")
        sources.append(source)
    with tempfile.TemporaryDirectory(prefix="wipfmu_compile_") as tmp:
        isolated(["--compile", str(stdlib), tmp, *sources], f"compiling {platform}'s standard library")
        return stdlib_archive(compiled_tree(Path(tmp)))


def _extension_files(platform: str, probe: Probe, dynload: Path, library: bytes) -> dict[str, bytes]:
    """``platform``'s extension modules in ``dynload`` of the probed names (path under resources/ ->
    content); a name not among them must be built into its libpython (``library``)."""
    files = {}
    for name in probe.extension_names():
        found = sorted(dynload.glob(f"{name}.cpython-*-{TRIPLETS[platform]}.so"))
        if found:
            files[f"{folder(platform)}/lib-dynload/{found[0].name}"] = found[0].read_bytes()
        elif f"PyInit_{name}\0".encode() not in library:
            raise NativeBuildError(f"{platform}'s Python has no extension module {name}, which the slaves import")
    return files


def _windows_files(platform: str, probe: Probe) -> dict[str, bytes]:
    """The embeddable distribution's DLL and C runtime, its whole standard library (pythonXY.zip),
    the .pyd modules of the probed extension modules' names (the others are built into the DLL) and
    the distribution's DLLs that those need."""
    from .interpreters import interpreter

    root = interpreter(platform)
    home, tag = folder(platform), VERSION.replace(".", "")
    files = {f"{home}/python{tag}.dll": (root / f"python{tag}.dll").read_bytes()}
    files[f"{home}/python{tag}.zip"] = (root / f"python{tag}.zip").read_bytes()
    for name in probe.extension_names():
        if (root / f"{name}.pyd").is_file():
            files[f"{home}/{name}.pyd"] = (root / f"{name}.pyd").read_bytes()
    needed = _needed_libraries(list(files.values()), [root], _DLL, ())
    files.update({f"{home}/{name}": data for name, data in needed.items()})
    return files


def _needed_libraries(
    binaries: list[bytes], folders: list[Path], pattern: re.Pattern, provided: tuple[str, ...]
) -> dict[str, bytes]:
    """File name -> content of every library in ``folders`` that ``binaries`` name in their
    imports (``pattern``: an ELF soname or a DLL's name, as it stands in the binary), and those that
    these name in turn; names starting with ``provided`` are the system's (never carried)."""
    found: dict[str, bytes] = {}
    pending = list(binaries)
    while pending:
        data = pending.pop()
        for match in pattern.finditer(data):
            name = match[1].decode()
            if name.startswith(provided) or name.lower() in {n.lower() for n in found}:
                continue
            path = next(
                (f / n.name for f in folders if f.is_dir() for n in f.iterdir() if n.name.lower() == name.lower()), None
            )
            if path is not None and path.is_file():
                found[path.name] = path.resolve().read_bytes()
                pending.append(found[path.name])
    return found
