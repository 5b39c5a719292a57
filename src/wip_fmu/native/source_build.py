"""The CPython that the Linux FMUs carry, built from source for an old glibc, so that they load
where Python's manylinux2014 wheels do (glibc 2.17: RHEL 7 and newer, Ubuntu 18.04's 2.27,
RHEL 8's 2.28, RHEL 9's 2.34), not only where the building machine's libpython does.

Made of Debian 12's source packages, each file pinned by its sha256 in ``pins.toml`` ([source]):
``python3.11``, upstream's 3.11.2 tarball with Debian's patch series (its security fixes to this
day among them), ``libffi`` for the ``_ctypes`` module (pythonfmu3 imports ctypes) and
``util-linux`` for libuuid, which the ``_uuid`` module links (both static and position-independent:
each module is then one file). Downloaded from the pinned Debian mirror's pool, checked,
unpacked with Python's tarfile, Debian's series applied with ``patch -p1``, and compiled by each
project's own configure and make, cross-compiling with the pinned zig for ``<arch>-linux-gnu.<glibc>``
(zig links against that glibc's symbol list, so nothing newer can be named), the building Python
being the build Python (the same 3.11). CPython's shared libpython and its standard extension
modules are kept, stripped, with the standard library's sources and the license texts, in the
user's cache under a key of everything they are made of (the pins, this file, zig's digest, the
building Python's version): a build after a model change builds nothing. Two builds at two paths
give the same bytes (a fixed SOURCE_DATE_EPOCH, the build folder mapped away, no symbols).

What cannot be had (no zig, make or patch, a source that is not served or not the pinned file)
raises PlatformUnavailableError: the build then carries what it can (``carried.py``) and says which
glibc that needs (``build.build_runtimes``).
"""

from __future__ import annotations

import hashlib
import json
import os
import platform as _machine
import re
import shutil
import subprocess
import sys
import tarfile
import tempfile
import urllib.error
import urllib.request
from pathlib import Path

from ..files import move_made_folder, private_folder, user_cache_folder
from .platforms import PLATFORMS, PlatformUnavailableError, pins, zig, zig_environment

HERE = Path(__file__).parent
#: the platforms whose interpreter is built from source
_LINUX = ("x86_64-linux", "aarch64-linux")
#: the file in a built interpreter's folder that says what made it
STAMP = "wip-fmu-source.json"
#: 1980-01-01, the FMUs' archive date: what __DATE__ and __TIME__ give (CPython's build info)
EPOCH = "315532800"
#: zig takes neither ``-Wl,-h<soname>`` (CPython's Makefile) nor answers ``-print-multiarch``
#: as gcc does: setup.py would then add the building machine's /usr/include/<triplet> to the
#: include path, mixing its glibc's headers with zig's
WRAPPER = """#!/bin/sh
for a; do
  shift
  case $a in
    -Wl,-h*) set -- "$@" "-Wl,-soname,${a#-Wl,-h}" ;;
    -print-multiarch) echo none; exit 0 ;;
    *) set -- "$@" "$a" ;;
  esac
done
exec "$WIP_ZIG" cc -target "$WIP_ZIG_TARGET" "$@"
"""
#: Debian builds pyexpat into its libpython (its setup-modules.diff), where the core headers that
#: its CVE-2026-4224 fix includes are allowed; as an extension module it must say it is one, as
#: CPython's other stdlib modules do (Modules/_json.c)
_PYEXPAT = ('#include "Python.h"\n', "#ifndef Py_BUILD_CORE_BUILTIN\n#  define Py_BUILD_CORE_MODULE 1\n#endif\n")


def glibc() -> tuple[int, int]:
    """The glibc the built interpreter (and the Linux runtimes zig compiles) link against."""
    major, minor = pins()["source"]["glibc"].split(".")[:2]
    return int(major), int(minor)


def built(platform: str) -> Path:
    """The folder of ``platform``'s interpreter built from source (built first when it is not in
    the cache): ``libpythonX.Y.so.1.0``, ``lib-dynload/``, ``Lib/`` (the standard library's
    sources) and ``notices/``. PlatformUnavailableError when it cannot be built here."""
    folder = cached(platform)
    if folder.is_dir() and (folder / STAMP).is_file():
        return folder
    pinned = pins()["source"]["python"]
    if pinned.rsplit(".", 1)[0] != f"{sys.version_info.major}.{sys.version_info.minor}":
        raise PlatformUnavailableError(
            f"the CPython sources pinned are {pinned}'s, and the FMUs carry the building Python's version, "
            f"{sys.version_info.major}.{sys.version_info.minor} (build with a Python 3.11, or pin its sources)"
        )
    for tool in ("make", "patch", "sh"):
        if shutil.which(tool) is None:
            raise PlatformUnavailableError(f"building its CPython from source needs '{tool}', which this machine lacks")
    compiler = zig()
    # autoconf builds cannot take a path with a space: they run in the system's temporary folder
    with private_folder(folder) as tmp, tempfile.TemporaryDirectory(prefix="wipfmu_cpython_") as work:
        if any(character.isspace() for character in work):
            raise PlatformUnavailableError(
                f"building its CPython from source needs a temporary folder with no space in its path, not "
                f"{work!r} (set TMPDIR)"
            )
        root = tmp / "made"
        _build(platform, compiler[0], Path(work), root)
        (root / STAMP).write_text(json.dumps(_inputs(platform), sort_keys=True))
        move_made_folder(root, folder, folder / STAMP)
    return folder


def ready(platform: str) -> Path | None:
    """``platform``'s interpreter built from source if it is in the cache (never builds it)."""
    if platform not in _LINUX:
        return None
    folder = cached(platform)
    return folder if (folder / STAMP).is_file() else None


def cached(platform: str) -> Path:
    """Where ``platform``'s built interpreter is kept (made by :func:`built`; it may not exist)."""
    key = hashlib.sha256(json.dumps(_inputs(platform), sort_keys=True).encode())
    key.update(Path(__file__).read_bytes())
    return user_cache_folder("build", "interpreters") / f"{platform}-source-{key.hexdigest()[:24]}"


def _inputs(platform: str) -> dict:
    return {
        "source": pins()["source"],
        "zig": pins()["zig"],
        "target": _target(platform),
        "python": sys.version.split()[0],
    }


def _target(platform: str) -> str:
    """zig's target of ``platform`` at the pinned glibc (``x86_64-linux-gnu.2.17``)."""
    arch = PLATFORMS[platform].target.split("-", 1)[0]
    return f"{arch}-linux-gnu.{pins()['source']['glibc']}"


def _build(platform: str, zig_executable: str, work: Path, root: Path) -> None:
    sources = {p["name"]: _unpacked(p, work / "downloads", work / p["name"]) for p in pins()["source"]["package"]}
    python, util_linux = sources["python3.11"], sources["util-linux"]
    _fix_pyexpat(python / "Modules" / "pyexpat.c")
    wrapper = work / "cc"
    wrapper.write_text(WRAPPER)
    wrapper.chmod(0o755)
    arch = _target(platform).split("-", 1)[0]
    env = {
        **zig_environment(),
        "WIP_ZIG": zig_executable,
        "WIP_ZIG_TARGET": _target(platform),
        "SOURCE_DATE_EPOCH": EPOCH,
        "LC_ALL": "C",
        "TZ": "UTC",
        "PYTHONHASHSEED": "0",
    }
    cross = [f"--host={arch}-linux-gnu", f"--build={_machine.machine()}-pc-linux-gnu", f"CC={wrapper}"]
    cross += [f"AR={zig_executable} ar", f"RANLIB={zig_executable} ranlib"]
    # no sanitizer (zig's default for C), and no path of this build in what is compiled
    cflags = f"-fno-sanitize=all -Wno-date-time -ffile-prefix-map={work}=."
    # the two libraries that extension modules link, static (position-independent) so that each
    # module is one file; configure is named relative to the build folder: its path is compiled in
    uuid_options = ["--disable-all-programs", "--enable-libuuid", "--disable-nls", "--without-systemd"]
    uuid_options += ["--without-python", "--disable-bash-completion"]
    uuid = _library(util_linux, work / "build-uuid", cross, cflags, env, uuid_options)
    _step(["make", f"-j{os.cpu_count() or 1}", "libuuid.la"], uuid, env, "util-linux's make")
    # libffi 3.4.4's static trampolines do not compile with clang 16 and newer (an implicit declaration)
    ffi_options = ["--disable-docs", "--disable-multi-os-directory", "--disable-exec-static-tramp"]
    ffi = _library(sources["libffi"], work / "build-ffi", cross, cflags, env, ffi_options)
    _step(["make", f"-j{os.cpu_count() or 1}"], ffi, env, "libffi's make")
    linked = work / "linked"  # libffi.a alone, where setup.py's search for it looks (-L)
    linked.mkdir()
    shutil.copyfile(ffi / ".libs" / "libffi.a", linked / "libffi.a")
    cpython = work / "build-python"
    cpython.mkdir()
    build_python = getattr(sys, "_base_executable", sys.executable)
    configure = [os.path.relpath(python / "configure", cpython), *cross, f"--with-build-python={build_python}"]
    configure += ["--enable-shared", "--without-ensurepip", "--disable-test-modules"]
    configure += [f"READELF={shutil.which('readelf') or 'readelf'}", "PKG_CONFIG=/bin/false"]
    configure += [f"CFLAGS={cflags}", f"LDFLAGS=-s -L{linked}", f"CPPFLAGS=-I{ffi / 'include'}"]
    configure += [f"LIBUUID_CFLAGS=-I{util_linux / 'libuuid' / 'src'}", f"LIBUUID_LIBS={uuid / '.libs' / 'libuuid.a'}"]
    # what configure cannot run to find out when cross-compiling: true of every Linux glibc
    configure += ["ac_cv_file__dev_ptmx=yes", "ac_cv_file__dev_ptc=no", "ac_cv_buggy_getaddrinfo=no"]
    _step(configure, cpython, env, "CPython's configure")
    version = f"{sys.version_info.major}.{sys.version_info.minor}"
    library = f"libpython{version}.so.1.0"
    make = ["make", f"-j{os.cpu_count() or 1}", f"libpython{version}.so", "sharedmods"]
    _step(make, cpython, env, "CPython's make")
    root.mkdir(parents=True)
    shutil.copyfile(cpython / library, root / library)
    (root / "lib-dynload").mkdir()
    for module in sorted((cpython / "build").glob(f"lib.*-{version}/*.so")):
        shutil.copyfile(module, root / "lib-dynload" / module.name)
    if not any((root / "lib-dynload").iterdir()):
        raise PlatformUnavailableError("building CPython from source gave no extension modules")
    shutil.copytree(python / "Lib", root / "Lib", ignore=shutil.ignore_patterns("test", "__pycache__", "idlelib"))
    notices = root / "notices"
    notices.mkdir()
    shutil.copyfile(python / "debian" / "copyright", notices / "CPython.txt")
    shutil.copyfile(python / "Modules" / "expat" / "COPYING", notices / "expat.txt")
    bsd = util_linux / "Documentation" / "licenses" / "COPYING.BSD-3-Clause"
    (notices / "libuuid.txt").write_bytes((util_linux / "libuuid" / "COPYING").read_bytes() + b"\n" + bsd.read_bytes())
    shutil.copyfile(sources["libffi"] / "LICENSE", notices / "libffi.txt")
    header = (python / "Modules" / "expat" / "expat.h").read_text()
    expat = ".".join(re.search(rf"#define XML_{part}_VERSION (\d+)", header)[1] for part in ("MAJOR", "MINOR", "MICRO"))  # type: ignore[index]
    packages = {p["name"]: p["version"] for p in pins()["source"]["package"]}
    versions = {"CPython": packages["python3.11"], "expat": expat, "libuuid": packages["util-linux"]}
    versions["libffi"] = packages["libffi"]
    (notices / "versions.json").write_text(json.dumps(versions, sort_keys=True))


def _library(tree: Path, build: Path, cross: list[str], cflags: str, env: dict[str, str], options: list[str]) -> Path:
    """The build folder of the autoconf project ``tree`` configured as a static library (then made by
    the caller)."""
    build.mkdir()
    configure = [os.path.relpath(tree / "configure", build), *cross, "--enable-static", "--disable-shared"]
    configure += ["--with-pic", *options, f"CFLAGS=-O2 {cflags}"]
    _step(configure, build, env, f"{tree.parent.name}'s configure")
    return build


def _step(command: list[str], cwd: Path, env: dict[str, str], what: str) -> None:
    """One step of the build, its output kept in ``cwd``'s log; PlatformUnavailableError naming the
    step, the log's last line and where the log is kept (the work folder is removed) when it fails."""
    log = cwd / "build.log"
    with log.open("a") as out:
        done = subprocess.run(command, cwd=cwd, env=env, stdout=out, stderr=subprocess.STDOUT)
    if done.returncode != 0:
        last = [line for line in log.read_text(errors="replace").splitlines() if line.strip()][-1:] or ["failed"]
        kept = user_cache_folder("build", "interpreters") / f"failed-{cwd.name}.log"
        shutil.copyfile(log, kept)
        raise PlatformUnavailableError(f"{what} failed building its CPython from source ({kept}): {last[0][:200]}")


def _fix_pyexpat(source: Path) -> None:
    text = source.read_text()
    if '"pycore_' in text and "Py_BUILD_CORE_MODULE" not in text and text.startswith(_PYEXPAT[0]):
        source.write_text(_PYEXPAT[1] + text)


def _download(url: str, target: Path, sha256: str, what: str) -> None:
    """``url`` into ``target``, checked against ``sha256``."""
    try:
        with urllib.request.urlopen(url, timeout=60) as response:
            data = response.read()
    except (urllib.error.URLError, OSError) as why:
        raise PlatformUnavailableError(f"{what} cannot be had from {url}: {why}") from None
    found = hashlib.sha256(data).hexdigest()
    if found != sha256:
        raise PlatformUnavailableError(f"{what}: {target.name} is not the pinned file (its sha256 is {found})")
    target.write_bytes(data)


def _unpacked(package: dict, downloads: Path, into: Path) -> Path:
    """A pinned source package (its files downloaded into ``downloads`` and checked) unpacked into
    ``into``, Debian's patch series applied: the source tree."""
    name, version = package["name"], package["version"]
    what = f"Debian's source package {name} {version} (update [source] in {HERE / 'pins.toml'})"
    downloads.mkdir(parents=True, exist_ok=True)
    pool = f"{pins()['source']['mirror']}/pool/main/{name[:4] if name.startswith('lib') else name[0]}/{name}"
    for file_name, sha256 in package["files"].items():
        if not (downloads / file_name).is_file():
            _download(f"{pool}/{file_name}", downloads / file_name, sha256, what)
    upstream = next(f for f in package["files"] if ".orig.tar." in f)
    debian = next(f for f in package["files"] if ".debian.tar." in f)
    with tarfile.open(downloads / upstream) as archive:
        archive.extractall(into, filter="data")
    top = [p for p in into.iterdir()]
    if len(top) != 1 or not top[0].is_dir():
        raise PlatformUnavailableError(f"{what}: {upstream} does not hold one top folder")
    tree = top[0]
    with tarfile.open(downloads / debian) as archive:
        archive.extractall(tree, filter="data")
    series = tree / "debian" / "patches" / "series"
    for line in series.read_text().splitlines() if series.is_file() else []:
        patch = line.split("#", 1)[0].strip()
        if patch:
            command = ["patch", "-p1", "--quiet", "--forward", "--no-backup-if-mismatch", "-i"]
            done = subprocess.run([*command, str(tree / "debian" / "patches" / patch)], cwd=tree, capture_output=True)
            if done.returncode != 0:
                raise PlatformUnavailableError(f"{what}: its patch {patch} does not apply")
    return tree
