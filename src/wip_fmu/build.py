"""Build the three FMUs with pythonfmu.

The FMU code (``wip_fmu.model`` and ``wip_fmu.fmi``) is bundled into each FMU's resources as a
package named ``wipfmu_<hash of its source>``, and each slave script gets a module name of its
own: all pythonfmu FMUs in a process share one ``sys.modules`` (first import wins), so FMUs built
from the same code share one copy, FMUs from other code never pick up ours, and a host that has
imported the installed ``wip_fmu`` still runs the bundled code.
"""

from __future__ import annotations

import hashlib
import tempfile
from dataclasses import dataclass
from pathlib import Path

from . import __version__

PACKAGE_DIR = Path(__file__).parent
BUNDLED = ("model", "fmi")


@dataclass(frozen=True)
class FmuSpec:
    """One FMU: its model identifier, and the module of ``wip_fmu.fmi`` that holds its class."""

    name: str
    module: str


# pythonfmu 0.7.0's findClass executes the slave script again in the module's namespace at each
# fmi2Instantiate and then releases one reference to that namespace that it never took: a script
# that defines no function of its own loses its namespace at the second instance. The last line
# keeps one reference per execution.
SCRIPT = """\
\"\"\"Slave script of {name}: the class lives in the bundled package {package}.\"\"\"

from {package}.fmi.{module} import {name}  # noqa: F401

globals().setdefault("_namespace_refs", []).append(globals())
"""

FMUS = (FmuSpec("WipPlant", "plant"), FmuSpec("WipObserver", "observer"), FmuSpec("WipController", "controller"))


def bundle_sources() -> dict[str, bytes]:
    """Relative path -> content of every file bundled into the FMUs."""
    files = {}
    for sub in BUNDLED:
        for path in sorted((PACKAGE_DIR / sub).glob("*.py")):
            files[f"{sub}/{path.name}"] = path.read_bytes()
    return files


def bundle_name(files: dict[str, bytes] | None = None) -> str:
    """The bundled package's name: ``wipfmu_`` and a hash of the bundled source."""
    digest = hashlib.sha256()
    for path, content in sorted((files or bundle_sources()).items()):
        digest.update(path.encode() + b"\0" + content + b"\0")
    digest.update(__version__.encode())
    return f"wipfmu_{digest.hexdigest()[:12]}"


def build_fmus(dest: Path) -> list[Path]:
    """Write ``WipPlant.fmu``, ``WipObserver.fmu`` and ``WipController.fmu`` into ``dest``."""
    from pythonfmu.builder import FmuBuilder

    dest.mkdir(parents=True, exist_ok=True)
    files = bundle_sources()
    package = bundle_name(files)
    built = []
    with tempfile.TemporaryDirectory(prefix="wipfmu_build_") as tmp:
        root = Path(tmp)
        bundle = root / package
        for path, content in files.items():
            (bundle / path).parent.mkdir(parents=True, exist_ok=True)
            (bundle / path).write_bytes(content)
        (bundle / "__init__.py").write_text(
            f'"""wip-fmu {__version__}, bundled into the FMUs."""\n\n__version__ = "{__version__}"\n'
        )
        for spec in FMUS:
            script = root / f"{spec.name.lower()}_{package[len('wipfmu_') :]}.py"
            script.write_text(SCRIPT.format(package=package, module=spec.module, name=spec.name))
            target = dest / f"{spec.name}.fmu"
            target.unlink(missing_ok=True)
            FmuBuilder.build_FMU(
                script,
                dest=target,
                project_files=[bundle],
                canHandleVariableCommunicationStepSize=True,
                canGetAndSetFMUstate=True,
                canSerializeFMUstate=True,
            )
            built.append(target)
    return built


def is_current(dest: Path) -> bool:
    """Whether ``dest`` holds the three FMUs, built from the code installed now."""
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
