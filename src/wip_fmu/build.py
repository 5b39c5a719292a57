"""Build the FMUs: pythonfmu writes each model description and archive, then each FMU is finished
with wip-fmu's runtime as its binary (``wip_fmu.native``) into a reproducible archive.

The FMU code (``wip_fmu.model`` and ``wip_fmu.fmi``) is bundled into each FMU's resources as a
package named ``wipfmu_<hash of its source>``, and each slave script gets a module name of its
own: all pythonfmu FMUs in a process share one ``sys.modules`` (first import wins), so FMUs built
from the same code share one copy, FMUs from other code never pick up ours, and a host that has
imported the installed ``wip_fmu`` still runs the bundled code. The Python side of pythonfmu
(or pythonfmu3) is bundled the same way, as ``wipfmu_pythonfmu_<hash>`` (its builder left out), so
that another exporter's ``pythonfmu`` in the same process is never ours, nor ours theirs. Each FMU
also carries the interpreter its slaves need (``native/carried.py``), for hosts with no Python.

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
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from . import FMI_VERSIONS, __version__
from .archive import write as write_archive
from .bundle import (
    PACKAGE_DIR,
    SCRIPT,
    WRAPPERS,
    bundle_name,
    bundle_sources,
    point_at_vendored,
    vendored_name,
    vendored_sources,
)
from .bytecode import bytecode
from .errors import InputError
from .files import naming_machine_errors, writing
from .fmu_documentation import documentation, documentation_page
from .model.disturbances import Sum, to_data
from .native import NativeBuildError, compile_runtime
from .registry import DISTURBANCE, FMUS, FmuEntry

if TYPE_CHECKING:
    from .native.carried import Carried

#: the FMI versions the build writes
VERSIONS = FMI_VERSIONS


def build_fmus(
    dest: Path,
    specs: tuple[FmuEntry, ...] = FMUS,
    resources: dict[str, bytes] | None = None,
    fmi: int = 2,
    platforms: Sequence[str] | None = None,
    report: Callable[[str], None] | None = None,
) -> list[Path]:
    """Write one ``<name>.fmu`` per spec of ``specs`` (the plant, observer, controller and LQR
    by default) into ``dest``, of FMI version ``fmi`` (2 or 3: the same models, another wrapper);
    ``resources`` are extra files (name -> content) for the FMUs' resources folder. The FMUs hold
    binaries for ``platforms`` (names of ``native/platforms.py``; None: every one that can be built
    here, ``report`` told in one line which were left out and why; PlatformUnavailableError when one
    asked for cannot be built, before anything is written)."""
    if fmi not in VERSIONS:
        raise InputError(f"FMI version {fmi}: the build writes {' or '.join(map(str, VERSIONS))}")
    with naming_machine_errors(dest, "building the FMUs there"):
        return _build_fmus(dest, specs, resources, fmi, platforms, report)


def _build_fmus(
    dest: Path,
    specs: tuple[FmuEntry, ...],
    resources: dict[str, bytes] | None,
    fmi: int,
    platforms: Sequence[str] | None,
    report: Callable[[str], None] | None,
) -> list[Path]:
    runtimes = build_runtimes(fmi, platforms, report)
    if fmi == 3:
        from pythonfmu3.builder import FmuBuilder
    else:
        from pythonfmu.builder import FmuBuilder

    dest.mkdir(parents=True, exist_ok=True)
    files = bundle_sources(fmi)
    package = bundle_name(files, fmi)
    wrapper = WRAPPERS[fmi]
    drafts = []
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
            bases = (wrapper.model_exchange_bases if spec.model_exchange else None) or wrapper.bases
            # pythonfmu(3)'s builder looks for a subclass of its own slave class: the script imports the
            # installed one here, and our copy once the FMU is finished (_finished_entries)
            fields = dict(package=package, vendored=vendored_name(wrapper.package), module=spec.module)
            fields.update(name=spec.name, model=spec.model, bases=bases, version=wrapper.version)
            imports = wrapper.imports.format(package=package, vendored=wrapper.package)
            script.write_text(SCRIPT.format(**fields, imports=imports))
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
                    needsExecutionTool=False,
                )
            drafts.append((spec, draft))
        _forget(package)  # pythonfmu imported it from this temporary folder to write the model descriptions
        carried = _carry([draft for _, draft in drafts], root / "probe", runtimes, fmi)
        # every module of every FMU compiled in one go: finish_fmu then finds them in the cache
        bytecode({n: d for _, draft in drafts for n, d in _finished_entries(draft, fmi).items() if _is_module(n)})
        built = []
        for spec, draft in drafts:
            target = dest / spec.file
            finish_fmu(draft, target, spec.name, runtimes, fmi, carried)
            built.append(target)
    return built


def build_runtimes(
    fmi: int, platforms: Sequence[str] | None = None, report: Callable[[str], None] | None = None
) -> dict[str, bytes]:
    """Platform name -> FMI version ``fmi``'s runtime for it, and each platform's interpreter made
    ready (fetched into the cache): for ``platforms`` (each one must be had: PlatformUnavailableError),
    or None: this machine's and every other that can be had, ``report`` told of those left out."""
    from .native.carried import fallback
    from .native.interpreters import interpreter
    from .native.platforms import (
        PLATFORMS,
        PlatformUnavailableError,
        cross_compiled,
        host_platform,
        is_host,
        parse,
        zig,
    )
    from .native.source_build import built

    host = host_platform()
    chosen = parse(list(platforms)) if platforms else [p for p in PLATFORMS.values()]
    runtimes: dict[str, bytes] = {}
    left_out: dict[str, list[str]] = {}  # why -> the platforms left out for it
    fallbacks: list[str] = []
    for platform in chosen:
        try:
            runtime = compile_runtime(fmi, platform=platform.name)
            if platform.layer == "platform_posix.c":
                source, why = None, ""
                try:
                    source = built(platform.name)
                    if not cross_compiled(platform):  # the interpreter from the cache, the runtime by cc
                        zig()
                except PlatformUnavailableError as reason:
                    why = str(reason)
                if why:
                    carried = fallback(platform.name, runtime, source)
                    fallbacks.append(f"{platform.name}: {why}; its FMUs carry {carried}")
            elif not is_host(platform):
                interpreter(platform.name)
            runtimes[platform.name] = runtime
        except PlatformUnavailableError as why:
            if platforms or (host is not None and platform == host):
                raise PlatformUnavailableError(f"platform {platform.name}: {why}") from None
            left_out.setdefault(str(why), []).append(platform.name)
    if report is not None:
        if left_out:
            reasons = "; ".join(f"{', '.join(names)}: {why}" for why, names in left_out.items())
            report(f"the FMUs hold no binaries for {reasons}")
        for line in fallbacks:
            report(line)
    return runtimes


def _carry(drafts: list[Path], folder: Path, runtimes: dict[str, bytes], fmi: int) -> Carried:
    """The interpreters that the slaves of ``drafts`` need, found with their resources as finished."""
    from .native.carried import carry  # what only a build needs: not imported by a run's check of its FMUs

    modules = []
    for draft in drafts:
        for name, data in _finished_entries(draft, fmi).items():
            if name.startswith("resources/"):
                (folder / name).parent.mkdir(parents=True, exist_ok=True)
                (folder / name).write_bytes(data)
        modules.append((folder / "resources/slavemodule.txt").read_text().strip())
    return carry(folder / "resources", modules, runtimes)


#: what pythonfmu and pythonfmu3 write and the finished FMU does not hold: their binaries (replaced
#: by the runtime, for each platform built), their Python side as it was found in
#: this process (bundled again from the installed distribution, under a name of our own), and
#: pythonfmu3's C++ sources
_NOT_KEPT = re.compile(r"binaries/|sources/|resources/pythonfmu3?/")
_STAMP = re.compile(r' generationDateAndTime="[^"]*"')
_TOOL = re.compile(r' generationTool="[^"]*"')
#: the FMUs' icon, and where each FMI version has it (FMI 2.0: model.png at the top; FMI 3.0:
#: terminalsAndIcons/icon.png), which tools show for the FMU
ICON = PACKAGE_DIR / "assets" / "icon.png"
ICONS = {2: "model.png", 3: "terminalsAndIcons/icon.png"}
#: what the runtime reads when it is instantiated (the header of native/fmi2_runtime.c)
RUNTIME_CONFIG = "resources/runtime.txt"
#: the interfaces of the model description that the runtime serves
INTERFACES = ("CoSimulation", "ModelExchange")
#: runtime.txt's ``state=`` lines, each written when the model description declares its capability
#: (FMI 2.0 spells it FMUstate, FMI 3.0 FMUState): the runtime refuses the state calls of the others
STATE_CAPABILITIES = (
    ("get-and-set", re.compile(r'\bcanGetAndSetFMU[sS]tate="true"')),
    ("serialize", re.compile(r'\bcanSerializeFMU[sS]tate="true"')),
)


def _finished_entries(draft: Path, fmi: int) -> dict[str, bytes]:
    """``draft``'s entries as the finished FMU holds them, but for the binary and runtime.txt: the
    Python side of pythonfmu(3) bundled under a name of its own, and every import of it pointed there."""
    package = WRAPPERS[fmi].package
    vendored = vendored_name(package)
    entries = {name: data for name, data in _entries(draft).items() if not _NOT_KEPT.match(name)}
    for name, data in entries.items():
        if _is_module(name):
            entries[name] = point_at_vendored(data, package, vendored)
    entries.update({f"resources/{vendored}/{name}": data for name, data in vendored_sources(package).items()})
    return entries


def finish_fmu(
    draft: Path,
    target: Path,
    identifier: str,
    runtime: bytes | dict[str, bytes],
    fmi: int = 2,
    carried: Carried | None = None,
) -> None:
    """Write ``target`` from pythonfmu's (``fmi`` 2) or pythonfmu3's (3) ``draft``: the runtime (one
    per platform name, or bytes: this machine's) as the binary of the model ``identifier`` with its
    configuration, the Python side of pythonfmu(3)
    bundled (a host needs none installed), the ``carried`` interpreter (None: the FMU runs only in
    a process that has a Python), no time stamp, a token (GUID) from the content, a reproducible
    archive."""
    wrapper = WRAPPERS[fmi]
    token = re.compile(f' {wrapper.token}="[^"]*"')
    entries = _finished_entries(draft, fmi)
    entries.update(bytecode({name: data for name, data in entries.items() if _is_module(name)}))
    from .native.platforms import PLATFORMS, host_platform, platforms_in

    host = host_platform()
    if not isinstance(runtime, dict) and host is None:
        raise NativeBuildError("this machine is none of the FMUs' platforms: give the runtime of each by its name")
    runtimes = runtime if isinstance(runtime, dict) else {host.name: runtime}  # type: ignore[union-attr]
    for platform, binary in runtimes.items():
        entries[PLATFORMS[platform].binary(fmi, identifier)] = binary
    module = entries["resources/slavemodule.txt"].decode().strip()
    xml = entries.pop("modelDescription.xml").decode("utf-8")
    offered = [f"interface={name}" for name in INTERFACES if f"<{name} " in xml or f"<{name}>" in xml]
    states = [f"state={line}" for line, capability in STATE_CAPABILITIES if capability.search(xml)]
    config = [f"class={identifier}", f"module={module}", *offered, *states]
    if carried is not None:
        config += carried.config
    tool = f"wip-fmu {__version__} ({'PythonFMU3' if fmi == 3 else 'PythonFMU'}, wip-fmu runtime)"
    xml = _TOOL.sub(f' generationTool="{tool}"', _STAMP.sub("", xml, count=1))
    entries.update(documentation(identifier, wrapper.package, carried))
    entries["documentation/index.html"] = documentation_page(xml, sorted(platforms_in(list(entries))))
    entries[ICONS[fmi]] = ICON.read_bytes()
    held = carried.digests if carried is not None else {}
    guid = _content_token(xml, token, "\n".join(config).encode(), entries, held)
    entries["modelDescription.xml"] = token.sub(f' {wrapper.token}="{guid}"', xml, count=1).encode("utf-8")
    entries[RUNTIME_CONFIG] = "".join(f"{line}\n" for line in [f"guid={guid}", *config]).encode()
    _write_archive(target, entries, carried.archive if carried is not None else None)


def _is_module(name: str) -> bool:
    """Whether an FMU's entry is Python source the slaves import (not the carried interpreter's)."""
    return name.startswith("resources/") and name.endswith(".py")


def _entries(draft: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(draft) as archive:
        return {name: archive.read(name) for name in archive.namelist() if not name.endswith("/")}


def _content_token(
    xml: str, attribute: re.Pattern, config: bytes, entries: dict[str, bytes], held: dict[str, str]
) -> str:
    """A GUID-shaped hash of the model description (without its token), ``config``, every entry
    and the sha256 of each entry ``held`` by the carried interpreter's archive: the same source
    gives the same token, and the token changes exactly when the FMU does."""
    digest = hashlib.sha256(attribute.sub("", xml, count=1).encode() + config)
    for name in sorted(entries.keys() | held.keys()):
        content = entries[name] if name in entries else f"sha256:{held[name]}".encode()
        digest.update(b"\0" + name.encode() + b"\0" + content)
    return "{" + str(uuid.UUID(bytes=digest.digest()[:16])) + "}"


def _write_archive(target: Path, entries: dict[str, bytes], template: Path | None = None) -> None:
    """Write the archive beside ``target`` and move it in: a process that opens ``target`` meanwhile
    (another run building the same folder) reads the old FMU or the new one, never half of one."""
    with writing(target) as temporary:
        write_archive(temporary, entries, template)


def _forget(package: str) -> None:
    for name in [m for m in sys.modules if m == package or m.startswith(f"{package}.")]:
        del sys.modules[name]


def build_disturbance_fmu(dest: Path, total: Sum) -> Path:
    """The disturbance FMU (``registry.DISTURBANCE``) in ``dest``, whose output ``tau_ex`` is
    ``total`` (a scenario's disturbance)."""
    from .fmi.disturbance import DEFINITION

    definition = json.dumps(to_data(total), indent=1).encode()
    return build_fmus(dest, (DISTURBANCE,), {DEFINITION: definition})[0]


def is_current(dest: Path, fmi: int = 2) -> bool:
    """Whether ``dest`` holds the FMUs of FMI version ``fmi`` that ``build_fmus`` writes, built
    from the code installed now."""
    import zipfile

    package = bundle_name(bundle_sources(fmi), fmi)
    for spec in FMUS:
        try:
            with zipfile.ZipFile(dest / spec.file) as fmu:
                if f"resources/{package}/__init__.py" not in fmu.namelist():
                    return False
        except (OSError, zipfile.BadZipFile):
            return False
    return True


def current_fmus(fmi: int = 2, report: Callable[[str], None] | None = None) -> Path:
    """The folder of the FMUs of FMI version ``fmi`` wherever wip-fmu is installed (the
    checkout's ``fmus/``, else a per-user cache: :func:`wip_fmu.locations.fmu_folder`), built
    there first when missing or built from other code; ``report`` is told when it builds, and
    which platforms it leaves out."""
    from .locations import fmu_folder

    folder = fmu_folder(fmi)
    if not is_current(folder, fmi):
        if report is not None:
            report(f"building the FMI {fmi}.0 FMUs into {folder}/")
        build_fmus(folder, fmi=fmi, report=report)
    return folder
