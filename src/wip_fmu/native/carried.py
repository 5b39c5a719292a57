"""The Python interpreter each FMU carries, so that it runs where no Python is installed.

Under ``resources/pythonX.Y/`` (X.Y the building Python's version) an FMU holds:

- ``libpythonX.Y.so.1.0``: the building Python's own library, stripped;
- ``stdlib.zip``: the standard-library modules its slaves import, compiled (``carry_probe.py``
  says how they are found);
- ``lib-dynload/``: the extension modules among them, stripped;
- ``lib/``: the shared libraries those need that glibc does not provide (``libffi`` for
  ``ctypes``, ``libuuid`` for ``uuid``), stripped.

The runtime starts that interpreter only in a process that has no Python (carried_python.c); in
one that has, it uses the host's, and our own master does not even extract the folder
(:func:`~wip_fmu.native.carried_entries.is_carried`). The lines it reads are written into
``resources/runtime.txt``: ``python`` (the home), ``libpython``, ``preload`` (the libraries,
loaded first), ``path`` (the module search path, nothing else), ``file`` (path, size and CRC-32
of every carried file, checked before anything is loaded), ``glibc`` (the newest glibc symbol
version any carried file or the runtime needs, checked against the machine's).
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import io
import json
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path

from ..archive import DATE, add_entries
from ..files import user_cache_folder, writing
from . import NativeBuildError

VERSION = f"{sys.version_info.major}.{sys.version_info.minor}"
#: the carried interpreter's folder, under resources/
FOLDER = f"python{VERSION}"
LIBPYTHON = f"libpython{VERSION}.so.1.0"
_GLIBC = re.compile(rb"GLIBC_(\d+)\.(\d+)(?:\.\d+)?\0")
#: the lines of runtime.txt that describe the carried interpreter
CONFIG_KEYS = ("python", "libpython", "preload", "path", "file", "glibc")
PROBE = Path(__file__).parent / "carry_probe.py"
#: codecs a slave may meet without importing them itself (file names, log text)
CODECS = ("encodings.ascii", "encodings.latin_1", "encodings.utf_8")


@dataclass(frozen=True)
class Carried:
    """What the build adds to each FMU: ``archive``, the files as the FMUs hold them (under
    ``resources/``, compressed once), ``digests`` the sha256 of each by its name there, the lines
    of runtime.txt that describe them, and ``glibc`` the newest glibc they need."""

    archive: Path
    digests: dict[str, str]
    config: tuple[str, ...]
    glibc: tuple[int, int]


def libpython() -> Path:
    """The building Python's shared library."""
    libdir = Path(sysconfig.get_config_var("LIBDIR") or sys.base_prefix + "/lib")
    multiarch = sysconfig.get_config_var("MULTIARCH") or ""
    for candidate in (libdir / LIBPYTHON, libdir / multiarch / LIBPYTHON):
        if candidate.is_file():
            return candidate.resolve()
    raise NativeBuildError(
        f"the FMUs carry the building Python's {LIBPYTHON}, and {sys.executable} has none in {libdir} "
        f"(a statically linked Python): build with a Python that has it (pyenv's, or install libpython{VERSION})"
    )


def _strip_command() -> list[str]:
    strip = os.environ.get("STRIP", "strip")
    if shutil.which(strip) is None:
        raise NativeBuildError(f"building the FMUs needs '{strip}' (binutils) to strip the carried interpreter")
    return [strip, "--strip-unneeded"]


def stripped(path: Path) -> bytes:
    """``path``'s shared library without its symbols for debugging (what a linker does not need)."""
    with tempfile.TemporaryDirectory(prefix="wipfmu_strip_") as tmp:
        out = Path(tmp) / path.name
        done = subprocess.run([*_strip_command(), "-o", str(out), str(path)], capture_output=True, text=True)
        if done.returncode != 0:
            raise NativeBuildError(f"stripping {path} failed: {done.stderr.strip()}")
        return out.read_bytes()


def glibc_needed(binaries: list[bytes]) -> tuple[int, int]:
    """The newest ``GLIBC_x.y`` symbol version that any of ``binaries`` names (its dynamic string
    table lists every version it needs)."""
    versions = [(int(m[1]), int(m[2])) for data in binaries for m in _GLIBC.finditer(data)]
    return max(versions, default=(2, 17))


def function_imports(resources: Path) -> list[str]:
    """The absolute names of the modules that the Python code under ``resources`` imports inside
    functions (a slave may run them at any call)."""
    names: set[str] = set()
    for path in sorted(resources.rglob("*.py")):
        package = ".".join(path.relative_to(resources).with_suffix("").parts[:-1])
        for function in ast.walk(ast.parse(path.read_bytes(), str(path))):
            if not isinstance(function, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            for node in ast.walk(function):
                if isinstance(node, ast.Import):
                    names.update(alias.name for alias in node.names)
                elif isinstance(node, ast.ImportFrom):
                    relative = "." * node.level + (node.module or "")
                    names.add(importlib.util.resolve_name(relative, package) if node.level else relative)
    return sorted(names)


def carry(resources: Path, modules: list[str], runtime: bytes) -> Carried:
    """The interpreter that the slave script ``modules`` in ``resources`` (an FMU's resources
    folder, bundled code in place) need, with the ``runtime`` binary they run under: from the
    user's cache when the same interpreter, the same import statements and the same runtime made
    it before (a build where only the models changed), else found and kept there."""
    folder = user_cache_folder("build", "carried")
    key = _carry_key(resources, modules, runtime)
    archive, described = folder / f"{key}.zip", folder / f"{key}.json"
    try:
        known = json.loads(described.read_text())
        if archive.is_file():
            return Carried(archive, dict(known["digests"]), tuple(known["config"]), tuple(known["glibc"]))
    except (OSError, ValueError, KeyError, TypeError):
        pass  # not made yet, or damaged: made again
    files, config, glibc = _probed(resources, modules, runtime)
    entries = {f"resources/{name}": data for name, data in files.items()}
    with writing(archive) as partial, zipfile.ZipFile(partial, "w") as made:
        add_entries(made, entries)
    digests = {name: hashlib.sha256(data).hexdigest() for name, data in entries.items()}
    with writing(described) as partial:
        partial.write_text(json.dumps({"digests": digests, "config": config, "glibc": glibc}))
    return Carried(archive, digests, config, glibc)


#: what a carried interpreter is made of besides the Python that runs the build and the FMUs' code
_MAKERS = (Path(__file__), PROBE)
_HASH = re.compile(r"[0-9a-f]{12}")  # the bundle's content hash in its package and script names


def _carry_key(resources: Path, modules: list[str], runtime: bytes) -> str:
    """The sha256 of what :func:`_probed` depends on: this Python (its executable and library),
    every line of the code under ``resources`` that names ``import`` (a superset of its import
    statements: what the probe finds follows from them), the slave ``modules``, the ``runtime``,
    and the code that finds and packs them."""
    digest = hashlib.sha256(_HASH.sub("*", f"{sys.version}\0{sorted(modules)}").encode())
    for made in (Path(sys.executable).resolve(), libpython()):
        status = made.stat()
        digest.update(f"{made}\0{status.st_size}\0{status.st_mtime_ns}\0".encode())
    digest.update(hashlib.sha256(runtime).digest())
    for maker in _MAKERS:
        digest.update(maker.read_bytes())
    for path in sorted(resources.rglob("*.py")):
        digest.update(_HASH.sub("*", str(path.relative_to(resources))).encode() + b"\0")
        lines = [line.strip() for line in path.read_bytes().splitlines() if b"import" in line]
        digest.update(_HASH.sub("*", b"\n".join(lines).decode("utf-8", "replace")).encode() + b"\0")
    return digest.hexdigest()[:32]


def _probed(
    resources: Path, modules: list[str], runtime: bytes
) -> tuple[dict[str, bytes], tuple[str, ...], tuple[int, int]]:
    """:func:`carry`'s interpreter, found by the probe: its files (path under resources/ ->
    content), their lines of runtime.txt, the newest glibc they need."""
    with tempfile.TemporaryDirectory(prefix="wipfmu_carry_") as tmp:
        out = Path(tmp)
        # no site packages, and a fixed hash seed: the compiled modules are the same bytes in every build
        env = {"PYTHONHASHSEED": "0", "PATH": os.environ.get("PATH", "/usr/bin:/bin")}
        optional = [*function_imports(resources), *CODECS]
        command = [sys.executable, "-S", "-s", str(PROBE), str(resources), str(out), *modules, "--", *optional]
        done = subprocess.run(command, capture_output=True, text=True, env=env, cwd=tmp)
        if done.returncode != 0:
            raise NativeBuildError(f"finding what the slaves import failed:\n{done.stderr.strip()}")
        found = json.loads((out / "carried.json").read_text())
        compiled = {str(p.relative_to(out / "stdlib")): p.read_bytes() for p in (out / "stdlib").rglob("*.pyc")}
    files = {f"{FOLDER}/stdlib.zip": stdlib_archive(compiled), f"{FOLDER}/{LIBPYTHON}": stripped(libpython())}
    for extension in found["extensions"]:
        files[f"{FOLDER}/lib-dynload/{Path(extension).name}"] = stripped(Path(extension))
    for library in found["libraries"]:
        files[f"{FOLDER}/lib/{Path(library).name}"] = stripped(Path(library))
    glibc = glibc_needed([runtime, *(data for name, data in files.items() if not name.endswith(".zip"))])
    return files, tuple(config_lines(files, glibc)), glibc


def stdlib_archive(modules: dict[str, bytes]) -> bytes:
    """The carried ``stdlib.zip`` of ``modules`` (path in the standard library -> compiled module):
    sorted, dated 1980-01-01, stored uncompressed (the carried interpreter needs no zlib to read
    it; the FMU's own archive compresses it)."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_STORED) as archive:
        for name in sorted(modules):
            info = zipfile.ZipInfo(name, date_time=DATE)
            info.external_attr = 0o644 << 16
            archive.writestr(info, modules[name])
    return buffer.getvalue()


def config_lines(files: dict[str, bytes], glibc: tuple[int, int], prefix: str = "") -> list[str]:
    """The lines of runtime.txt for the carried ``files`` (path from the carried folder's parent ->
    content), each path under ``prefix`` (relative to the FMU's resources)."""
    lines = [f"python={prefix}{FOLDER}", f"libpython={prefix}{FOLDER}/{LIBPYTHON}"]
    lines += [f"preload={prefix}{name}" for name in sorted(files) if name.startswith(f"{FOLDER}/lib/")]
    lines += [f"path={prefix}{FOLDER}/stdlib.zip", f"path={prefix}{FOLDER}/lib-dynload"]
    lines += [f"file={prefix}{name} {len(data)} {zlib.crc32(data):08x}" for name, data in sorted(files.items())]
    return [*lines, f"glibc={glibc[0]}.{glibc[1]}"]


def share(entries: dict[str, bytes]) -> dict[str, bytes]:
    """A container FMU's ``entries`` (archive name -> content) with the interpreters that its
    embedded FMUs (``resources/<n>/``) carry held once, at ``resources/<FOLDER>/``: the union of
    their files and of their standard-library modules, each embedded runtime.txt pointed there.
    All of them are loaded in the container's process, where one interpreter serves them all."""
    configs = sorted(n for n in entries if re.fullmatch(r"resources/[^/]+/resources/runtime\.txt", n))
    files: dict[str, bytes] = {}
    modules: dict[str, bytes] = {}
    glibc = (2, 17)
    for config in configs:
        root = config.rsplit("/", 1)[0]
        lines = entries[config].decode().splitlines()
        if not any(line.startswith("python=") for line in lines):
            continue
        for name in [n for n in entries if n.startswith(f"{root}/{FOLDER}/")]:
            inner, data = name[len(root) + 1 :], entries.pop(name)
            if inner == f"{FOLDER}/stdlib.zip":
                with zipfile.ZipFile(io.BytesIO(data)) as archive:
                    modules.update({item: archive.read(item) for item in archive.namelist()})
            else:
                files[inner] = data
        needed = [line.split("=", 1)[1] for line in lines if line.startswith("glibc=")]
        glibc = max([glibc, *((int(v.split(".")[0]), int(v.split(".")[1])) for v in needed)])
    if not modules:
        return entries
    files[f"{FOLDER}/stdlib.zip"] = stdlib_archive(modules)
    entries.update({f"resources/{name}": data for name, data in files.items()})
    for config in configs:
        lines = entries[config].decode().splitlines()
        if any(line.startswith("python=") for line in lines):
            kept = [line for line in lines if line.split("=", 1)[0] not in CONFIG_KEYS]
            shared = config_lines(files, glibc, prefix="../../")  # from resources/<n>/resources/
            entries[config] = "".join(f"{line}\n" for line in [*kept, *shared]).encode()
    return entries
