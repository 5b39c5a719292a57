"""Build the FMUs: pythonfmu writes each model description and archive, then each FMU is finished
with wip-fmu's runtime as its binary (``wip_fmu.native``) into a reproducible archive.

The FMU code (``wip_fmu.model`` and ``wip_fmu.fmi``) is bundled into each FMU's resources as a
package named ``wipfmu_<hash of its source>``, and each slave script gets a module name of its
own: all pythonfmu FMUs in a process share one ``sys.modules`` (first import wins), so FMUs built
from the same code share one copy, FMUs from other code never pick up ours, and a host that has
imported the installed ``wip_fmu`` still runs the bundled code.

Reproducible: the archive's entries are sorted, dated 1980-01-01 and compressed alike, the model
description loses pythonfmu's time stamp, and the GUID is a hash of everything else in the FMU:
the same source gives the same bytes, and the GUID changes exactly when the FMU does.
"""

from __future__ import annotations

import hashlib
import json
import re
import sys
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

from . import __version__
from .model.disturbances import Sum, to_data
from .native import SOURCES as RUNTIME_SOURCES
from .native import compile_runtime, libpython_candidates

PACKAGE_DIR = Path(__file__).parent
BUNDLED = ("model", "fmi")


@dataclass(frozen=True)
class FmuSpec:
    """One FMU: its model identifier, the module of ``wip_fmu.fmi`` that holds its classes, and
    its model class (the FMI 2.0 class is ``name``; the FMI 3.0 one is made on ``model``)."""

    name: str
    module: str
    model: str
    exchange: bool = False  # FMI 3.0: also Model Exchange


# All pythonfmu FMUs of a process share sys.modules: when an FMU built from the same code ran
# before and its extracted folder is gone (fmpy removes it when the FMU is freed), the bundle in
# sys.modules points at nothing, and a module it had not loaded yet cannot be found. The script
# then forgets that bundle and imports the one in its own resources.
SCRIPT = """\
\"\"\"Slave script of {name}: its model lives in the bundled package {package}.\"\"\"

import os
import sys

if not all(os.path.isdir(path) for path in getattr(sys.modules.get("{package}"), "__path__", ())):
    for _module in [m for m in sys.modules if m == "{package}" or m.startswith("{package}.")]:
        del sys.modules[_module]

from {package}.fmi.{module} import {model}  # noqa: E402
{imports}


class {name}({model}, {bases}):
    \"\"\"{name} as an FMI {version} co-simulation FMU.\"\"\"
"""


class Wrapper(NamedTuple):
    """One FMI version's wrapper: its module (the other version's is not bundled), its imports in
    the slave script, the bases after the model, those of a model that also offers Model
    Exchange (None: co-simulation only); and how its FMU is finished: the path of the runtime in
    the archive, the pythonfmu distribution whose Python side is bundled, and the model
    description's attribute that holds the token the runtime checks."""

    module: str
    imports: str
    bases: str
    version: str
    exchange_bases: str | None
    binary: str
    package: str
    token: str


# pythonfmu3 finds the slave class by matching `class X(...Fmi3Slave...):` in the script's text;
# pythonfmu takes the longest hierarchy. fmi3.WipExchange3 says why its bases come in this order.
WRAPPERS = {
    2: Wrapper(
        "fmi/fmi2.py",
        "from {package}.fmi.fmi2 import WipSlave  # noqa: E402",
        "WipSlave",
        "2.0",
        None,
        "binaries/linux64/{identifier}.so",
        "pythonfmu",
        "guid",
    ),
    3: Wrapper(
        "fmi/fmi3.py",
        "from pythonfmu3 import Fmi3Slave  # noqa: E402\n\n"
        "from {package}.fmi.fmi3 import ModelExchange, WipExchange3, WipSlave3  # noqa: E402, F401",
        "WipSlave3, Fmi3Slave",
        "3.0",
        "WipSlave3, WipExchange3, Fmi3Slave, ModelExchange",
        "binaries/x86_64-linux/{identifier}.so",
        "pythonfmu3",
        "instantiationToken",
    ),
}

FMUS = (
    FmuSpec("WipPlant", "plant", "PlantModel", exchange=True),
    FmuSpec("WipObserver", "observer", "ObserverModel"),
    FmuSpec("WipController", "controller", "ControllerModel"),
    FmuSpec("WipLqr", "lqr", "LqrModel"),
)
#: built per scenario by the exports, with the scenario's disturbance in its resources
DISTURBANCE = FmuSpec("WipDisturbance", "disturbance", "DisturbanceModel")
#: the FMI versions the build writes
VERSIONS = (2, 3)


def bundle_sources(fmi: int = 2) -> dict[str, bytes]:
    """Relative path -> content of every file bundled into the FMUs of FMI version ``fmi`` (the
    models, and the wrapper of that version only: the other's imports a package not bundled)."""
    others = {wrapper.module for version, wrapper in WRAPPERS.items() if version != fmi}
    files = {}
    for sub in BUNDLED:
        for path in sorted((PACKAGE_DIR / sub).glob("*.py")):
            if f"{sub}/{path.name}" not in others:
                files[f"{sub}/{path.name}"] = path.read_bytes()
    return files


def bundle_name(files: dict[str, bytes] | None = None) -> str:
    """The bundled package's name: ``wipfmu_`` and a hash of the bundled source and of the runtime's
    (so that FMUs built before either changed are not taken as current)."""
    digest = hashlib.sha256()
    for path, content in sorted((files or bundle_sources()).items()):
        digest.update(path.encode() + b"\0" + content + b"\0")
    for source in RUNTIME_SOURCES:
        digest.update(source.read_bytes())
    digest.update(__version__.encode())
    return f"wipfmu_{digest.hexdigest()[:12]}"


def build_fmus(
    dest: Path, specs: tuple[FmuSpec, ...] = FMUS, resources: dict[str, bytes] | None = None, fmi: int = 2
) -> list[Path]:
    """Write one ``<name>.fmu`` per spec of ``specs`` (the plant, observer, controller and LQR
    by default) into ``dest``, of FMI version ``fmi`` (2 or 3: the same models, another wrapper);
    ``resources`` are extra files (name -> content) for the FMUs' resources folder."""
    if fmi not in VERSIONS:
        raise ValueError(f"FMI version {fmi}: the build writes {' or '.join(map(str, VERSIONS))}")
    if fmi == 3:
        from pythonfmu3.builder import FmuBuilder
    else:
        from pythonfmu.builder import FmuBuilder

    dest.mkdir(parents=True, exist_ok=True)
    runtime = compile_runtime(fmi)
    files = bundle_sources(fmi)
    package = bundle_name(files)
    built = []
    _forget(package)  # an earlier build or run in this process may have left it pointing at nothing
    with tempfile.TemporaryDirectory(prefix="wipfmu_build_") as tmp:
        root = Path(tmp)
        bundle = root / package
        for path, content in files.items():
            (bundle / path).parent.mkdir(parents=True, exist_ok=True)
            (bundle / path).write_bytes(content)
        (bundle / "__init__.py").write_text(
            f'"""wip-fmu {__version__}, bundled into the FMUs."""\n\n__version__ = "{__version__}"\n'
        )
        extra = []
        for name, content in (resources or {}).items():
            (root / name).write_bytes(content)
            extra.append(root / name)
        for spec in specs:
            # the two versions' bundles differ (their wrappers), so do their package and script names:
            # FMUs of both in one process share sys.modules, where the first import of a name wins
            script = root / f"{spec.name.lower()}_{package[len('wipfmu_') :]}.py"
            wrapper = WRAPPERS[fmi]
            bases = wrapper.exchange_bases if spec.exchange and wrapper.exchange_bases else wrapper.bases
            fields = dict(package=package, module=spec.module, name=spec.name, model=spec.model)
            imports = wrapper.imports.format(package=package)
            script.write_text(SCRIPT.format(**fields, imports=imports, bases=bases, version=wrapper.version))
            target = dest / f"{spec.name}.fmu"
            target.unlink(missing_ok=True)
            draft = root / f"{spec.name}.draft.fmu"
            if fmi == 3:  # its capabilities are set on the model description (fmi/fmi3.py)
                # pythonfmu3 takes a folder and names the archive after the model
                draft = FmuBuilder.build_FMU(script, dest=root / "fmi3", project_files=[bundle, *extra])
            else:
                FmuBuilder.build_FMU(
                    script,
                    dest=draft,
                    project_files=[bundle, *extra],
                    canHandleVariableCommunicationStepSize=True,
                    canGetAndSetFMUstate=True,
                    canSerializeFMUstate=True,
                )
            finish_fmu(draft, target, spec.name, runtime, fmi)
            built.append(target)
        _forget(package)  # pythonfmu imported it from this temporary folder to write the model descriptions
    return built


#: what pythonfmu and pythonfmu3 write and the finished FMU does not hold: their binaries (replaced
#: by the runtime for x86_64 Linux; Windows is not built yet), their Python side as it was found in
#: this process (bundled again from the installed distribution), and pythonfmu3's C++ sources
_NOT_KEPT = re.compile(r"binaries/|sources/|resources/pythonfmu3?/")
_STAMP = re.compile(r' generationDateAndTime="[^"]*"')
_TOOL = re.compile(r' generationTool="[^"]*"')
_DATE = (1980, 1, 1, 0, 0, 0)
#: what the runtime reads when it is instantiated (the header of native/fmi2_runtime.c)
RUNTIME_CONFIG = "resources/runtime.txt"
#: the interfaces of the model description that the runtime serves
INTERFACES = ("CoSimulation", "ModelExchange")


def finish_fmu(draft: Path, target: Path, identifier: str, runtime: bytes, fmi: int = 2) -> None:
    """Write ``target`` from pythonfmu's (``fmi`` 2) or pythonfmu3's (3) ``draft``: the runtime as
    the binary of the model ``identifier`` with its configuration, the Python side of pythonfmu(3)
    bundled (a host needs none installed), no time stamp, a token (GUID) from the content, a
    reproducible archive."""
    wrapper = WRAPPERS[fmi]
    token = re.compile(f' {wrapper.token}="[^"]*"')
    entries = {name: data for name, data in _entries(draft).items() if not _NOT_KEPT.match(name)}
    entries.update(_package_sources(wrapper.package))
    entries[wrapper.binary.format(identifier=identifier)] = runtime
    module = entries["resources/slavemodule.txt"].decode().strip()
    xml = entries.pop("modelDescription.xml").decode("utf-8")
    offered = [f"interface={name}" for name in INTERFACES if f"<{name} " in xml or f"<{name}>" in xml]
    config = [f"class={identifier}", f"module={module}", *offered]
    config += [f"libpython={line}" for line in libpython_candidates()]
    tool = f"wip-fmu {__version__} ({'PythonFMU3' if fmi == 3 else 'PythonFMU'}, wip-fmu runtime)"
    xml = _TOOL.sub(f' generationTool="{tool}"', _STAMP.sub("", xml, count=1))
    guid = _content_token(xml, token, "\n".join(config).encode(), entries)
    entries["modelDescription.xml"] = token.sub(f' {wrapper.token}="{guid}"', xml, count=1).encode("utf-8")
    entries[RUNTIME_CONFIG] = "".join(f"{line}\n" for line in [f"guid={guid}", *config]).encode()
    _write_archive(target, entries)


def _entries(draft: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(draft) as archive:
        return {name: archive.read(name) for name in archive.namelist() if not name.endswith("/")}


def _content_token(xml: str, attribute: re.Pattern, config: bytes, entries: dict[str, bytes]) -> str:
    """A GUID-shaped hash of the model description (without its token), ``config`` and every entry:
    the same source gives the same token, and the token changes exactly when the FMU does."""
    digest = hashlib.sha256(attribute.sub("", xml, count=1).encode() + config)
    for name in sorted(entries):
        digest.update(b"\0" + name.encode() + b"\0" + entries[name])
    return "{" + str(uuid.UUID(bytes=digest.digest()[:16])) + "}"


def _write_archive(target: Path, entries: dict[str, bytes]) -> None:
    with zipfile.ZipFile(target, "w") as archive:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if name.startswith("binaries/") else 0o644) << 16
            archive.writestr(info, entries[name], compresslevel=9)


def _package_sources(package: str) -> dict[str, bytes]:
    """``resources/<package>/*.py`` from the installed distribution (pythonfmu or pythonfmu3).
    pythonfmu's builder copies the files beside the ``pythonfmu`` that this process imported, which
    is an FMU's bundled copy, its folder since deleted, once an FMU was loaded here first (all
    pythonfmu FMUs share sys.modules)."""
    from importlib import metadata

    folder = Path(metadata.distribution(package).locate_file(package))
    return {f"resources/{package}/{path.name}": path.read_bytes() for path in sorted(folder.glob("*.py"))}


def _forget(package: str) -> None:
    for name in [m for m in sys.modules if m == package or m.startswith(f"{package}.")]:
        del sys.modules[name]


def build_disturbance_fmu(dest: Path, total: Sum) -> Path:
    """``WipDisturbance.fmu`` in ``dest``, whose output ``tau_ex`` is ``total`` (a scenario's disturbance)."""
    from .fmi.disturbance import DEFINITION

    definition = json.dumps(to_data(total), indent=1).encode()
    return build_fmus(dest, (DISTURBANCE,), {DEFINITION: definition})[0]


def is_current(dest: Path, fmi: int = 2) -> bool:
    """Whether ``dest`` holds the FMUs of FMI version ``fmi`` that ``build_fmus`` writes, built
    from the code installed now."""
    import zipfile

    package = bundle_name(bundle_sources(fmi))
    for spec in FMUS:
        try:
            with zipfile.ZipFile(dest / f"{spec.name}.fmu") as fmu:
                if f"resources/{package}/__init__.py" not in fmu.namelist():
                    return False
        except (OSError, zipfile.BadZipFile):
            return False
    return True
