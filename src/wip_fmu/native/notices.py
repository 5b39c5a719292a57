"""The license notices and the software bill of materials of what an FMU carries for each platform:
the CPython it carries and the libraries beside it, whose terms ask that their notices go with
every copy (CPython's PSF License; libffi's, libuuid's, expat's and zlib's; the Microsoft
Distributable Code of the Windows build, whose terms are in the CPython build's LICENSE.txt).

Where each text comes from: the building Python's own ``LICENSE.txt`` and, for the libraries the
build machine gives (x86_64 Linux), the ``copyright`` file of the Debian package that holds each
(``dpkg -S``; ``/usr/share/licenses/`` elsewhere); the embeddable distribution's ``LICENSE.txt``
for Windows; the pinned Debian packages' ``copyright`` files for AArch64. A library whose notice
cannot be found stops the build with one line: an FMU that a company ships must hold them all.
"""

from __future__ import annotations

import json
import platform as _platform
import shutil
import subprocess
import sysconfig
from dataclasses import dataclass
from pathlib import Path

from . import NativeBuildError
from .platforms import PLATFORMS, is_host, pins
from .source_build import ready


@dataclass(frozen=True)
class Component:
    """One carried piece of software: its ``name``, ``version``, SPDX ``license``, the notice's text
    (``notice``), and the carried files it is (paths under resources/)."""

    name: str
    version: str
    license: str
    notice: bytes
    files: tuple[str, ...]


#: the libraries a carried interpreter may need, by the start of their file name: their SPDX
#: license and the Debian package that holds them
LIBRARIES = {
    "libffi": ("MIT", "libffi8"),
    "libuuid": ("BSD-3-Clause", "libuuid1"),
    "libexpat": ("MIT", "libexpat1"),
    "libz": ("Zlib", "zlib1g"),
}


def _library(file_name: str) -> tuple[str, str]:
    """(SPDX license, Debian package) of a carried library's file."""
    return next((v for start, v in LIBRARIES.items() if file_name.startswith(start)), ("NOASSERTION", ""))


def components(platform: str, files: dict[str, bytes], home: str) -> list[Component]:
    """What ``platform``'s carried ``files`` (path under resources/ -> content; the interpreter's
    folder ``home``) are, each with its notice."""
    if platform.endswith("-windows"):
        return _windows(platform, files, home)
    source = ready(platform)
    if source is not None:
        return _source(files, source)
    if is_host(PLATFORMS[platform]):
        return _host(files, home)
    return _debian(platform, files, home)


def _host(files: dict[str, bytes], home: str) -> list[Component]:
    license_file = Path(sysconfig.get_paths()["stdlib"]) / "LICENSE.txt"
    if not license_file.is_file():
        raise NativeBuildError(f"the carried CPython's license text is not at {license_file}: the FMUs must hold it")
    libraries = sorted(name for name in files if name.startswith(f"{home}/lib/"))
    expat = _expat(files, f"pyexpat.EXPAT_VERSION {_expat_version()}")
    inside = {f for c in expat for f in c.files}
    python = tuple(sorted(name for name in files if name not in libraries and name not in inside))
    found = [Component("CPython", _platform.python_version(), "PSF-2.0", license_file.read_bytes(), python), *expat]
    for name in libraries:
        package, version, notice = _system_notice(Path(name).name)
        found.append(Component(package, version, _library(Path(name).name)[0], notice, (name,)))
    return found


def _source(files: dict[str, bytes], root: Path) -> list[Component]:
    """The CPython built from Debian's sources (``source_build.py``, in ``root``): its notice is that
    package's copyright file, which holds Python's license and those of the code CPython
    incorporates; expat is inside pyexpat, libffi inside _ctypes, libuuid inside _uuid (each with its
    own notice)."""
    versions = json.loads((root / "notices" / "versions.json").read_text())
    notices = root / "notices"
    inside = {name: tuple(sorted(n for n in files if Path(n).name.startswith(start))) for name, start, _ in _INSIDE}
    python = tuple(sorted(set(files) - {f for held in inside.values() for f in held}))
    found = [Component("CPython", versions["CPython"], "PSF-2.0", (notices / "CPython.txt").read_bytes(), python)]
    for name, start, license_id in _INSIDE:
        if inside[name]:
            notice = (notices / f"{name}.txt").read_bytes()
            found.append(Component(f"{name} (in {start})", versions[name], license_id, notice, inside[name]))
    return found


#: the libraries that the interpreter built from source holds inside an extension module, and their licenses
_INSIDE = (("expat", "pyexpat", "MIT"), ("libffi", "_ctypes", "MIT"), ("libuuid", "_uuid", "BSD-3-Clause"))


def _expat(files: dict[str, bytes], version: str) -> list[Component]:
    """Expat, built into CPython's pyexpat extension module (its license, MIT, asks for its notice):
    the text of the build machine's libexpat package, the same terms."""
    carried = tuple(sorted(name for name in files if Path(name).name.startswith("pyexpat")))
    if not carried:
        return []
    _, _, notice = _system_notice("libexpat.so.1")
    return [Component("expat (in pyexpat)", version, "MIT", notice, carried)]


def _expat_version() -> str:
    import pyexpat

    return pyexpat.EXPAT_VERSION


def _windows(platform: str, files: dict[str, bytes], home: str) -> list[Component]:
    from .interpreters import interpreter

    pin = pins()["interpreter"][platform]
    text = (interpreter(platform) / "LICENSE.txt").read_bytes()
    # the build's text holds what it bundles (libffi, the Microsoft Distributable Code), not expat's
    expat = _expat(files, f"bundled with CPython {pin['python']}")
    inside = {f for c in expat for f in c.files}
    return [Component("CPython", pin["python"], "PSF-2.0", text, tuple(sorted(set(files) - inside))), *expat]


def _debian(platform: str, files: dict[str, bytes], home: str) -> list[Component]:
    """Each pinned Debian package: libpython3.11 the carried libpython, -stdlib (with -minimal's
    modules) the compiled standard library and extension modules, the others the libraries they
    hold; each file listed once."""
    from .interpreters import interpreter

    root = interpreter(platform)
    libraries = [n for n in files if n.startswith(f"{home}/lib/")]
    found = []
    for package in pins()["interpreter"][platform]["package"]:
        name = package["name"]
        notice = root / "usr" / "share" / "doc" / name / "copyright"
        if not notice.is_file():
            raise NativeBuildError(f"{platform}: Debian's {name} holds no copyright file at {notice}")
        if name.startswith("libpython"):
            license_id = "PSF-2.0"
            if name.endswith("-minimal"):
                carried = []  # its modules are in stdlib.zip with -stdlib's, listed there once
            elif name.endswith("-stdlib"):
                carried = [n for n in files if n not in libraries and not n.endswith(".so.1.0")]
            else:
                carried = [n for n in files if n.endswith(".so.1.0")]
        else:
            carried = [n for n in libraries if _library(Path(n).name)[1] == name]
            license_id = next((v[0] for v in LIBRARIES.values() if v[1] == name), "NOASSERTION")
        found.append(Component(name, package["version"], license_id, notice.read_bytes(), tuple(sorted(carried))))
    return found


def _system_notice(file_name: str) -> tuple[str, str, bytes]:
    """(package, version, notice text) of a library of this machine (by its carried file's name)."""
    if shutil.which("dpkg") is not None:
        arch = sysconfig.get_config_var("MULTIARCH") or f"{_platform.machine()}-linux-gnu"
        for folder in (f"/usr/lib/{arch}", f"/lib/{arch}", "/usr/lib", "/lib"):
            done = subprocess.run(["dpkg", "-S", f"{folder}/{file_name}"], capture_output=True, text=True)
            if done.returncode == 0 and ":" in done.stdout:
                package = done.stdout.split(":", 1)[0].strip()
                query = ["dpkg-query", "-W", "-f=${Version}", package]
                version = subprocess.run(query, capture_output=True, text=True).stdout.strip() or "unknown"
                notice = Path("/usr/share/doc") / package / "copyright"
                if notice.is_file():
                    return package, version, notice.read_bytes()
    stem = file_name.split(".so", 1)[0]
    for notice in sorted(Path("/usr/share/licenses").glob(f"{stem}*/*")):
        if notice.is_file():
            return notice.parent.name, "unknown", notice.read_bytes()
    raise NativeBuildError(
        f"the license notice of the carried {file_name} is not found on this machine (no Debian package holds it, "
        f"nothing under /usr/share/licenses/{stem}*): the FMUs must hold it"
    )
