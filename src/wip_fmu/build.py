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

from . import __version__
from .model.disturbances import Sum, to_data
from .native import SOURCE as RUNTIME_SOURCE
from .native import compile_runtime, libpython_candidates

PACKAGE_DIR = Path(__file__).parent
BUNDLED = ("model", "fmi")


@dataclass(frozen=True)
class FmuSpec:
    """One FMU: its model identifier, and the module of ``wip_fmu.fmi`` that holds its class."""

    name: str
    module: str


# All pythonfmu FMUs of a process share sys.modules: when an FMU built from the same code ran
# before and its extracted folder is gone (fmpy removes it when the FMU is freed), the bundle in
# sys.modules points at nothing, and a module it had not loaded yet cannot be found. The script
# then forgets that bundle and imports the one in its own resources.
SCRIPT = """\
\"\"\"Slave script of {name}: the class lives in the bundled package {package}.\"\"\"

import os
import sys

if not all(os.path.isdir(path) for path in getattr(sys.modules.get("{package}"), "__path__", ())):
    for _module in [m for m in sys.modules if m == "{package}" or m.startswith("{package}.")]:
        del sys.modules[_module]

from {package}.fmi.{module} import {name}  # noqa: E402, F401
"""

FMUS = (
    FmuSpec("WipPlant", "plant"),
    FmuSpec("WipObserver", "observer"),
    FmuSpec("WipController", "controller"),
    FmuSpec("WipLqr", "lqr"),
)
#: built per scenario by the exports, with the scenario's disturbance in its resources
DISTURBANCE = FmuSpec("WipDisturbance", "disturbance")


def bundle_sources() -> dict[str, bytes]:
    """Relative path -> content of every file bundled into the FMUs."""
    files = {}
    for sub in BUNDLED:
        for path in sorted((PACKAGE_DIR / sub).glob("*.py")):
            files[f"{sub}/{path.name}"] = path.read_bytes()
    return files


def bundle_name(files: dict[str, bytes] | None = None) -> str:
    """The bundled package's name: ``wipfmu_`` and a hash of the bundled source and of the runtime's
    (so that FMUs built before either changed are not taken as current)."""
    digest = hashlib.sha256()
    for path, content in sorted((files or bundle_sources()).items()):
        digest.update(path.encode() + b"\0" + content + b"\0")
    digest.update(RUNTIME_SOURCE.read_bytes())
    digest.update(__version__.encode())
    return f"wipfmu_{digest.hexdigest()[:12]}"


def build_fmus(dest: Path, specs: tuple[FmuSpec, ...] = FMUS, resources: dict[str, bytes] | None = None) -> list[Path]:
    """Write one ``<name>.fmu`` per spec of ``specs`` (the plant, observer, controller and LQR
    by default) into ``dest``; ``resources`` are extra files (name -> content) for the FMUs'
    resources folder."""
    from pythonfmu.builder import FmuBuilder

    dest.mkdir(parents=True, exist_ok=True)
    runtime = compile_runtime()
    files = bundle_sources()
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
            script = root / f"{spec.name.lower()}_{package[len('wipfmu_') :]}.py"
            script.write_text(SCRIPT.format(package=package, module=spec.module, name=spec.name))
            target = dest / f"{spec.name}.fmu"
            target.unlink(missing_ok=True)
            draft = root / f"{spec.name}.draft.fmu"
            FmuBuilder.build_FMU(
                script,
                dest=draft,
                project_files=[bundle, *extra],
                canHandleVariableCommunicationStepSize=True,
                canGetAndSetFMUstate=True,
                canSerializeFMUstate=True,
            )
            finish_fmu(draft, target, spec.name, runtime)
            built.append(target)
        _forget(package)  # pythonfmu imported it from this temporary folder to write the model descriptions
    return built


#: pythonfmu's own binaries, replaced by the runtime (linux64) or left out (win64: not built yet)
_PYTHONFMU_BINARIES = re.compile(r"binaries/[^/]+/")
_GUID = re.compile(r' guid="[^"]*"')
_STAMP = re.compile(r' generationDateAndTime="[^"]*"')
_TOOL = re.compile(r' generationTool="[^"]*"')
_DATE = (1980, 1, 1, 0, 0, 0)
#: what the runtime reads at fmi2Instantiate (the header of native/fmi2_runtime.c)
RUNTIME_CONFIG = "resources/runtime.txt"


def finish_fmu(draft: Path, target: Path, identifier: str, runtime: bytes) -> None:
    """Write ``target`` from pythonfmu's ``draft``: the runtime as ``binaries/linux64/<identifier>.so``
    with its configuration, no time stamp, a GUID from the content, a reproducible archive."""
    with zipfile.ZipFile(draft) as archive:
        entries = {name: archive.read(name) for name in archive.namelist() if not name.endswith("/")}
    entries = {name: data for name, data in entries.items() if not _PYTHONFMU_BINARIES.match(name)}
    entries = {name: data for name, data in entries.items() if not name.startswith("resources/pythonfmu/")}
    entries.update(_pythonfmu_sources())
    entries[f"binaries/linux64/{identifier}.so"] = runtime
    module = entries["resources/slavemodule.txt"].decode().strip()
    config = [f"class={identifier}", f"module={module}", *(f"libpython={line}" for line in libpython_candidates())]
    xml = entries.pop("modelDescription.xml").decode("utf-8")
    xml = _STAMP.sub("", xml, count=1)
    xml = _TOOL.sub(f' generationTool="wip-fmu {__version__} (PythonFMU, wip-fmu runtime)"', xml, count=1)
    digest = hashlib.sha256(_GUID.sub(' guid=""', xml, count=1).encode() + "\n".join(config).encode())
    for name in sorted(entries):
        digest.update(b"\0" + name.encode() + b"\0" + entries[name])
    guid = "{" + str(uuid.UUID(bytes=digest.digest()[:16])) + "}"
    entries["modelDescription.xml"] = _GUID.sub(f' guid="{guid}"', xml, count=1).encode("utf-8")
    entries[RUNTIME_CONFIG] = "".join(f"{line}\n" for line in [f"guid={guid}", *config]).encode()
    with zipfile.ZipFile(target, "w") as archive:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if name.startswith("binaries/") else 0o644) << 16
            archive.writestr(info, entries[name], compresslevel=9)


def _pythonfmu_sources() -> dict[str, bytes]:
    """``resources/pythonfmu/*.py`` from the installed distribution. pythonfmu's builder copies the
    files beside the ``pythonfmu`` that this process imported, which is an FMU's bundled copy, its
    folder since deleted, once an FMU was loaded here first (all pythonfmu FMUs share sys.modules)."""
    from importlib import metadata

    folder = Path(metadata.distribution("pythonfmu").locate_file("pythonfmu"))
    return {f"resources/pythonfmu/{path.name}": path.read_bytes() for path in sorted(folder.glob("*.py"))}


def _forget(package: str) -> None:
    for name in [m for m in sys.modules if m == package or m.startswith(f"{package}.")]:
        del sys.modules[name]


def build_disturbance_fmu(dest: Path, total: Sum) -> Path:
    """``WipDisturbance.fmu`` in ``dest``, whose output ``tau_ex`` is ``total`` (a scenario's disturbance)."""
    from .fmi.disturbance import DEFINITION

    definition = json.dumps(to_data(total), indent=1).encode()
    return build_fmus(dest, (DISTURBANCE,), {DEFINITION: definition})[0]


def is_current(dest: Path) -> bool:
    """Whether ``dest`` holds the FMUs that ``build_fmus`` writes, built from the code installed now."""
    import zipfile

    package = bundle_name()
    for spec in FMUS:
        try:
            with zipfile.ZipFile(dest / f"{spec.name}.fmu") as fmu:
                if f"resources/{package}/__init__.py" not in fmu.namelist():
                    return False
        except (OSError, zipfile.BadZipFile):
            return False
    return True
