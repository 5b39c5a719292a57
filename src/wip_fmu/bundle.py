"""What the FMUs bundle, and under which names: the FMU code (``wip_fmu.model``, ``wip_fmu.fmi``,
``errors.py``) as a package ``wipfmu_<hash of its source>``, the Python side of pythonfmu or
pythonfmu3 as ``wipfmu_<package>_<hash>``, and the slave script of each FMU with the wrapper of
its FMI version (``build.py`` says why each copy has a name of its own)."""

from __future__ import annotations

import hashlib
import re
import sys
from pathlib import Path
from typing import NamedTuple

from . import __version__
from .distributions import package_folder
from .native import SOURCES as RUNTIME_SOURCES

PACKAGE_DIR = Path(__file__).parent
#: the packages and the modules bundled into the FMUs
BUNDLED = ("model", "fmi")
BUNDLED_MODULES = ("errors.py",)


# All pythonfmu FMUs of a process share sys.modules: when an FMU built from the same code ran
# before and its extracted folder is gone (fmpy removes it when the FMU is freed), the bundle in
# sys.modules points at nothing, and a module it had not loaded yet cannot be found. The script
# then forgets that bundle and imports the one in its own resources.
SCRIPT = """\
\"\"\"Slave script of {name}: its model lives in the bundled package {package}.\"\"\"

import os
import sys

for _package in ("{package}", "{vendored}"):
    if not all(os.path.isdir(path) for path in getattr(sys.modules.get(_package), "__path__", ())):
        for _module in [m for m in sys.modules if m == _package or m.startswith(_package + ".")]:
            del sys.modules[_module]

from {package}.fmi.{module} import {model}  # noqa: E402
{imports}


class {name}({model}, {bases}):
    \"\"\"{name} as an FMI {version} co-simulation FMU.\"\"\"
"""


class Wrapper(NamedTuple):
    """One FMI version's wrapper: its module (the other version's is not bundled), its imports in
    the slave script, the bases after the model, those of a model that also offers Model
    Exchange (None: co-simulation only); and how its FMU is finished: the pythonfmu distribution
    whose Python side is bundled, and the model description's attribute that holds the token the
    runtime checks (the runtimes' paths are the platforms': ``native/platforms.py``)."""

    module: str
    imports: str
    bases: str
    version: str
    model_exchange_bases: str | None
    package: str
    token: str


# pythonfmu3 finds the slave class by matching `class X(...Fmi3Slave...):` in the script's text;
# pythonfmu takes the longest hierarchy. fmi3.WipModelExchange3 says why its bases come in this order.
WRAPPERS = {
    2: Wrapper(
        "fmi/fmi2.py",
        "from {package}.fmi.fmi2 import WipSlave  # noqa: E402",
        "WipSlave",
        "2.0",
        None,
        "pythonfmu",
        "guid",
    ),
    3: Wrapper(
        "fmi/fmi3.py",
        "from {vendored} import Fmi3Slave  # noqa: E402\n\n"
        "from {package}.fmi.fmi3 import ModelExchange, WipModelExchange3, WipSlave3  # noqa: E402, F401",
        "WipSlave3, Fmi3Slave",
        "3.0",
        "WipSlave3, WipModelExchange3, Fmi3Slave, ModelExchange",
        "pythonfmu3",
        "instantiationToken",
    ),
}


def bundle_sources(fmi: int = 2) -> dict[str, bytes]:
    """Relative path -> content of every file bundled into the FMUs of FMI version ``fmi`` (the
    models, and the wrapper of that version only: the other's imports a package not bundled)."""
    others = {wrapper.module for version, wrapper in WRAPPERS.items() if version != fmi}
    files = {name: (PACKAGE_DIR / name).read_bytes() for name in BUNDLED_MODULES}
    for sub in BUNDLED:
        for path in sorted((PACKAGE_DIR / sub).glob("*.py")):
            if f"{sub}/{path.name}" not in others:
                files[f"{sub}/{path.name}"] = path.read_bytes()
    return files


def bundle_name(files: dict[str, bytes] | None = None, fmi: int = 2) -> str:
    """The bundled package's name: ``wipfmu_`` and a hash of the bundled source, of the runtime's,
    of the pythonfmu(3) bundled beside it and of the building Python, which the FMUs carry (so that
    FMUs built before any of them changed are not taken as current)."""
    digest = hashlib.sha256()
    for path, content in sorted((files or bundle_sources(fmi)).items()):
        digest.update(path.encode() + b"\0" + content + b"\0")
    for source in RUNTIME_SOURCES:
        digest.update(source.read_bytes())
    digest.update(vendored_name(WRAPPERS[fmi].package).encode())
    digest.update(f"{__version__}\0{sys.version}".encode())
    return f"wipfmu_{digest.hexdigest()[:12]}"


#: pythonfmu(3) modules that only build FMUs: not bundled (they import much of the standard library)
_BUILD_ONLY = ("builder.py", "csvbuilder.py", "deploy.py", "__main__.py")
_BUILDER_IMPORT = re.compile(rb"^from \.builder import .*\n", re.MULTILINE)
_UPSTREAM_IMPORT = re.compile(rb"^(\s*from )(pythonfmu3?)\b", re.MULTILINE)


def vendored_sources(package: str) -> dict[str, bytes]:
    """File name -> content of the Python side of ``package`` (pythonfmu or pythonfmu3, from the
    installed distribution) as bundled: without the modules that build FMUs. (pythonfmu's builder
    would copy the files beside the ``pythonfmu`` that this process imported, which is an FMU's
    bundled copy, its folder since deleted, once an FMU was loaded here first.)"""
    folder = package_folder(package)
    files = {path.name: path.read_bytes() for path in sorted(folder.glob("*.py")) if path.name not in _BUILD_ONLY}
    files["__init__.py"] = _BUILDER_IMPORT.sub(b"", files["__init__.py"])
    return files


def vendored_name(package: str) -> str:
    """The name of our copy of ``package`` in an FMU: ``wipfmu_<package>_<hash of its files>``."""
    digest = hashlib.sha256()
    for name, content in sorted(vendored_sources(package).items()):
        digest.update(name.encode() + b"\0" + content + b"\0")
    return f"wipfmu_{package}_{digest.hexdigest()[:12]}"


def point_at_vendored(source: bytes, package: str, vendored: str) -> bytes:
    """``source`` with its ``from <package>...`` imports taken from our copy, ``vendored``."""
    return _UPSTREAM_IMPORT.sub(lambda m: m[1] + (vendored.encode() if m[2] == package.encode() else m[2]), source)
