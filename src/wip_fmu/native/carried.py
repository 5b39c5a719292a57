"""The Python interpreter each FMU carries, once per platform it has binaries for, so that it runs
where no Python is installed.

Under ``resources/pythonX.Y-<platform>/`` (X.Y the building Python's version, the platform as FMI
3.0 names it: :func:`folder`) an FMU holds, for Linux:

- ``libpythonX.Y.so.1.0``: CPython built from source for an old glibc (``source_build.py``);
  where that cannot be had, the building Python's own library, stripped (x86_64), or Debian's
  (aarch64: ``interpreters.py``);
- ``stdlib.zip``: the standard-library modules its slaves import, compiled (``carry_probe.py``
  says how they are found; another platform's are the same modules, compiled from its sources);
- ``lib-dynload/``: the extension modules among them;
- ``lib/``: with the fallbacks only, the shared libraries those need that glibc does not provide
  (``libffi`` for ``ctypes``, ``libuuid`` for ``uuid``; ``libz`` and ``libexpat`` for Debian's
  libpython): built from source, they are linked into the modules;

and for Windows the embeddable distribution's ``pythonXY.dll`` with the C runtime beside it, its
whole ``pythonXY.zip`` (the standard library, compiled) and the ``.pyd`` extension modules the
slaves import with the DLLs those need.

The runtime starts that interpreter only in a process that has no Python (carried_python.c); in
one that has, it uses the host's, and our own master does not even extract the folder
(:func:`~wip_fmu.native.carried_entries.is_carried`). The lines it reads are written into
``resources/runtime.txt``, each as ``<platform>:key=value`` (the runtime reads its own platform's):
``python`` (the home), ``libpython``, ``preload`` (the libraries, loaded first), ``path`` (the
module search path, nothing else), ``file`` (path, size and CRC-32 of every carried file, checked
before anything is loaded), ``glibc`` (Linux: the newest glibc symbol version any carried file or
the runtime needs, checked against the machine's).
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
from . import NativeBuildError, notices
from .source_build import ready

VERSION = f"{sys.version_info.major}.{sys.version_info.minor}"
#: where an FMU holds the license notices (FMI 3.0's documentation/licenses/; FMI 2.0 FMUs alike)
LICENSES = "documentation/licenses"
LIBPYTHON = f"libpython{VERSION}.so.1.0"
_GLIBC = re.compile(rb"GLIBC_(\d+)\.(\d+)(?:\.\d+)?\0")
#: the lines of runtime.txt that describe a carried interpreter (each as ``<platform>:key=value``)
CONFIG_KEYS = ("python", "libpython", "preload", "path", "file", "glibc")
PROBE = Path(__file__).parent / "carry_probe.py"
#: codecs a slave may meet without importing them itself (file names, log text)
CODECS = ("encodings.ascii", "encodings.latin_1", "encodings.utf_8")


def folder(platform: str) -> str:
    """The folder of ``platform``'s carried interpreter, under resources/."""
    return f"python{VERSION}-{platform}"


def config_key(line: str) -> tuple[str, str] | None:
    """(platform, key) of a runtime.txt line that describes a carried interpreter, else None."""
    head = line.split("=", 1)[0]
    platform, _, key = head.rpartition(":")
    return (platform, key) if platform and key in CONFIG_KEYS else None


@dataclass(frozen=True)
class Carried:
    """What the build adds to each FMU: ``archive``, the files as the FMUs hold them (under
    ``resources/``, compressed once), ``digests`` the sha256 of each by its name there, the lines
    of runtime.txt that describe them (every platform's), and ``glibc`` the newest glibc each Linux
    platform's files need."""

    archive: Path
    digests: dict[str, str]
    config: tuple[str, ...]
    glibc: dict[str, tuple[int, int]]
    #: each platform's carried software, for the FMU's bill of materials (``notices.Component``
    #: without its text, plus ``platform``; the texts are in the archive, under LICENSES)
    components: tuple[dict, ...] = ()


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


def carry(resources: Path, modules: list[str], runtimes: dict[str, bytes]) -> Carried:
    """The interpreters that the slave script ``modules`` in ``resources`` (an FMU's resources
    folder, bundled code in place) need, one per platform of ``runtimes`` (platform name -> the
    runtime binary they run under): from the user's cache when the same interpreters, the same
    import statements and the same runtimes made them before (a build where only the models
    changed), else found and kept there."""
    cache = user_cache_folder("build", "carried")
    key = _carry_key(resources, modules, runtimes)
    archive, described = cache / f"{key}.zip", cache / f"{key}.json"
    try:
        known = json.loads(described.read_text())
        if archive.is_file():
            needs = {name: (int(v[0]), int(v[1])) for name, v in known["glibc"].items()}
            return Carried(archive, dict(known["digests"]), tuple(known["config"]), needs, tuple(known["components"]))
    except (OSError, ValueError, KeyError, TypeError, IndexError, AttributeError):
        pass  # not made yet, or damaged: made again
    from .carried_files import platform_files  # it builds on this module

    probe = _probe(resources, modules)
    entries: dict[str, bytes] = {}
    config: list[str] = []
    glibc: dict[str, tuple[int, int]] = {}
    components: list[dict] = []
    for platform, runtime in sorted(runtimes.items()):
        files, libc = platform_files(platform, probe, runtime)
        entries.update({f"resources/{name}": data for name, data in files.items()})
        config += config_lines(platform, files, libc)
        if libc is not None:
            glibc[platform] = libc
        carried_files = {f"resources/{n}": d for n, d in files.items()}
        for component in notices.components(platform, carried_files, f"resources/{folder(platform)}"):
            notice = f"{LICENSES}/{platform}/{component.name}.txt"
            entries[notice] = component.notice
            fields = {"name": component.name, "version": component.version, "license": component.license}
            components.append({**fields, "platform": platform, "notice": notice, "files": list(component.files)})
    with writing(archive) as partial, zipfile.ZipFile(partial, "w") as made:
        add_entries(made, entries)
    digests = {name: hashlib.sha256(data).hexdigest() for name, data in entries.items()}
    with writing(described) as partial:
        partial.write_text(json.dumps({"digests": digests, "config": config, "glibc": glibc, "components": components}))
    return Carried(archive, digests, tuple(config), glibc, tuple(components))


#: what a carried interpreter is made of besides the Python that runs the build and the FMUs' code
_MAKERS = (
    Path(__file__),
    PROBE,
    Path(__file__).with_name("pins.toml"),
    Path(__file__).with_name("interpreters.py"),
    Path(__file__).with_name("notices.py"),
    Path(__file__).with_name("source_build.py"),
)
_HASH = re.compile(r"[0-9a-f]{12}")  # the bundle's content hash in its package and script names


def _carry_key(resources: Path, modules: list[str], runtimes: dict[str, bytes]) -> str:
    """The sha256 of what :func:`carry` depends on: this Python (its executable and library),
    every line of the code under ``resources`` that names ``import`` (a superset of its import
    statements: what the probe finds follows from them), the slave ``modules``, the ``runtimes``,
    and the code and pins that find and pack them."""
    digest = hashlib.sha256(_HASH.sub("*", f"{sys.version}\0{sorted(modules)}").encode())
    for made in (Path(sys.executable).resolve(), libpython()):
        status = made.stat()
        digest.update(f"{made}\0{status.st_size}\0{status.st_mtime_ns}\0".encode())
    for platform, runtime in sorted(runtimes.items()):
        digest.update(platform.encode() + b"\0" + hashlib.sha256(runtime).digest())
        digest.update(str(ready(platform)).encode() + b"\0")  # built from source, or the fallback
    for maker in _MAKERS:
        digest.update(maker.read_bytes())
    for path in sorted(resources.rglob("*.py")):
        digest.update(_HASH.sub("*", str(path.relative_to(resources))).encode() + b"\0")
        lines = [line.strip() for line in path.read_bytes().splitlines() if b"import" in line]
        digest.update(_HASH.sub("*", b"\n".join(lines).decode("utf-8", "replace")).encode() + b"\0")
    return digest.hexdigest()[:32]


@dataclass(frozen=True)
class Probe:
    """What the slaves import of the building Python: ``stdlib`` its standard-library modules
    compiled (path in the standard library, ``os.pyc`` -> content), ``extensions`` its extension
    modules' files, ``libraries`` the other shared libraries those mapped."""

    stdlib: dict[str, bytes]
    extensions: tuple[Path, ...]
    libraries: tuple[Path, ...]

    def extension_names(self) -> list[str]:
        """The extension modules' names (``_ctypes`` of ``_ctypes.cpython-311-x86_64-linux-gnu.so``)."""
        return sorted(path.name.split(".", 1)[0] for path in self.extensions)


def isolated(arguments: list[str], what: str) -> None:
    """The probe script run by this Python with no site packages and a fixed hash seed (so that its
    compiled modules are the same bytes in every build)."""
    env = {"PYTHONHASHSEED": "0", "PATH": os.environ.get("PATH", "/usr/bin:/bin")}
    with tempfile.TemporaryDirectory(prefix="wipfmu_probe_") as cwd:
        done = subprocess.run(
            [sys.executable, "-S", "-s", str(PROBE), *arguments], capture_output=True, text=True, env=env, cwd=cwd
        )
    if done.returncode != 0:
        raise NativeBuildError(f"{what} failed:\n{done.stderr.strip()}")


def compiled_tree(out: Path) -> dict[str, bytes]:
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*.pyc"))}


def _probe(resources: Path, modules: list[str]) -> Probe:
    """The building Python's part that the slave script ``modules`` in ``resources`` import."""
    with tempfile.TemporaryDirectory(prefix="wipfmu_carry_") as tmp:
        out = Path(tmp)
        optional = [*function_imports(resources), *CODECS]
        isolated([str(resources), str(out), *modules, "--", *optional], "finding what the slaves import")
        found = json.loads((out / "carried.json").read_text())
        compiled = compiled_tree(out / "stdlib")
    return Probe(compiled, tuple(map(Path, found["extensions"])), tuple(map(Path, found["libraries"])))


#: the GNU triplet of each Linux platform (in its extension modules' and sysconfig data's names)
TRIPLETS = {"x86_64-linux": "x86_64-linux-gnu", "aarch64-linux": "aarch64-linux-gnu"}


def fallback(platform: str, runtime: bytes, source: Path | None) -> str:
    """What a Linux ``platform``'s FMUs carry when zig cannot build for the old glibc: the CPython
    built from source (``source``, from the cache) beside a runtime of the machine's compiler, else
    the building Python's own libpython or Debian's for another machine; and the glibc that and the
    ``runtime`` need: the end of the build's line that says so."""
    from .interpreters import interpreter
    from .platforms import PLATFORMS, is_host

    if source is not None:
        what, library = "the CPython built from source and a runtime of this machine's compiler, which need", source
    elif is_host(PLATFORMS[platform]):
        what, library = "the building Python's libpython, which needs", libpython()
    else:
        what, library = "Debian's libpython, which needs", interpreter(platform) / "usr" / "lib" / TRIPLETS[platform]
    library = library / LIBPYTHON if library.is_dir() else library
    major, minor = glibc_needed([runtime, library.resolve().read_bytes()])
    return f"{what} glibc {major}.{minor} or newer"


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


def config_lines(platform: str, files: dict[str, bytes], glibc: tuple[int, int] | None, prefix: str = "") -> list[str]:
    """The lines of runtime.txt for ``platform``'s carried ``files`` (path from the carried folder's
    parent -> content), each path under ``prefix`` (relative to the FMU's resources)."""
    home = folder(platform)
    names = sorted(name for name in files if name.startswith(f"{home}/"))
    if platform.endswith("-windows"):
        tag = VERSION.replace(".", "")
        lines = [f"python={prefix}{home}", f"libpython={prefix}{home}/python{tag}.dll"]
        lines += [f"path={prefix}{home}/python{tag}.zip", f"path={prefix}{home}"]
    else:
        lines = [f"python={prefix}{home}", f"libpython={prefix}{home}/{LIBPYTHON}"]
        lines += [f"preload={prefix}{name}" for name in names if name.startswith(f"{home}/lib/")]
        lines += [f"path={prefix}{home}/stdlib.zip", f"path={prefix}{home}/lib-dynload"]
    lines += [f"file={prefix}{name} {len(files[name])} {zlib.crc32(files[name]):08x}" for name in names]
    if glibc is not None:
        lines.append(f"glibc={glibc[0]}.{glibc[1]}")
    return [f"{platform}:{line}" for line in lines]


def share(entries: dict[str, bytes]) -> dict[str, bytes]:
    """A container FMU's ``entries`` (archive name -> content) with the interpreters that its
    embedded FMUs (``resources/<n>/``) carry held once per platform, at ``resources/<folder>/``:
    the union of their files and of their ``stdlib.zip`` modules, each embedded runtime.txt pointed
    there. All of them are loaded in the container's process, where one interpreter serves them all."""
    from .platforms import PLATFORMS

    configs = sorted(n for n in entries if re.fullmatch(r"resources/[^/]+/resources/runtime\.txt", n))
    files: dict[str, dict[str, bytes]] = {}  # platform -> its carried files (but stdlib.zip)
    modules: dict[str, dict[str, bytes]] = {}  # platform -> the union of its stdlib.zip modules
    glibc: dict[str, tuple[int, int]] = {}
    for config in configs:
        root = config.rsplit("/", 1)[0]
        named = [(config_key(line), line) for line in entries[config].decode().splitlines()]
        for (platform, key), line in [(d, line) for d, line in named if d is not None and d[0] in PLATFORMS]:
            if key == "glibc":
                major, minor = line.split("=", 1)[1].split(".")[:2]
                glibc[platform] = max(glibc.get(platform, (2, 17)), (int(major), int(minor)))
        for platform in sorted({d[0] for d, _ in named if d is not None and d[0] in PLATFORMS}):
            home = folder(platform)
            for name in [n for n in entries if n.startswith(f"{root}/{home}/")]:
                inner, data = name[len(root) + 1 :], entries.pop(name)
                if inner == f"{home}/stdlib.zip":
                    with zipfile.ZipFile(io.BytesIO(data)) as archive:
                        modules.setdefault(platform, {}).update({i: archive.read(i) for i in archive.namelist()})
                else:
                    files.setdefault(platform, {})[inner] = data
    platforms = sorted(files.keys() | modules.keys())
    if not platforms:
        return entries
    for platform in platforms:
        held = files.setdefault(platform, {})
        if modules.get(platform):
            held[f"{folder(platform)}/stdlib.zip"] = stdlib_archive(modules[platform])
        entries.update({f"resources/{name}": data for name, data in held.items()})
    for config in configs:
        lines = entries[config].decode().splitlines()
        kept = [line for line in lines if config_key(line) is None]
        if len(kept) == len(lines):
            continue
        for platform in platforms:  # from resources/<n>/resources/
            kept += config_lines(platform, files[platform], glibc.get(platform), prefix="../../")
        entries[config] = "".join(f"{line}\n" for line in kept).encode()
    return entries
