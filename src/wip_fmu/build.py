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
from typing import TYPE_CHECKING, NamedTuple

from . import FMI_VERSIONS, __version__
from .archive import write as write_archive
from .bytecode import bytecode
from .distributions import package_folder
from .errors import InputError
from .files import naming_machine_errors, writing
from .model.disturbances import Sum, to_data
from .native import SOURCES as RUNTIME_SOURCES
from .native import NativeBuildError, compile_runtime
from .registry import DISTURBANCE, FMUS, FmuEntry

if TYPE_CHECKING:
    from .native.carried import Carried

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

#: the FMI versions the build writes
VERSIONS = FMI_VERSIONS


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


def _point_at_vendored(source: bytes, package: str, vendored: str) -> bytes:
    """``source`` with its ``from <package>...`` imports taken from our copy, ``vendored``."""
    return _UPSTREAM_IMPORT.sub(lambda m: m[1] + (vendored.encode() if m[2] == package.encode() else m[2]), source)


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
            entries[name] = _point_at_vendored(data, package, vendored)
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


def license_text(distribution: str) -> bytes:
    """The license file of the installed ``distribution`` (its dist-info's ``licenses/``)."""
    from importlib import metadata

    from .locations import CHECKOUT

    files = metadata.files(distribution) or []
    found = [Path(str(f.locate())) for f in files if "licenses/" in str(f) or f.name.upper().startswith("LICEN")]
    if distribution == "wip-fmu" and CHECKOUT is not None:
        found.append(CHECKOUT / "LICENSE")  # a checkout's metadata may be its egg-info, whose paths are the tree's
    license_file = next((path for path in found if path.is_file()), None)
    if license_file is None:
        raise NativeBuildError(f"{distribution} is installed without its license file: the FMUs must hold it")
    return license_file.read_bytes()


def documentation(identifier: str, package: str, carried: Carried | None) -> dict[str, bytes]:
    """The FMU's ``documentation/``: the license notices of what it holds under
    ``documentation/licenses/`` (its index ``license.txt``, wip-fmu's and pythonfmu's own; the carried
    software's come in the carried archive) and the bill of materials ``documentation/sbom.cdx.json``
    (CycloneDX 1.5: each component, its version, license, notice and the sha256 of its files)."""
    from importlib import metadata

    from .native.carried import LICENSES

    own: list[dict] = []
    texts: dict[str, bytes] = {}
    for name in ("wip-fmu", package):
        notice = f"{LICENSES}/{name}.txt"
        fields = {"name": name, "version": metadata.version(name), "license": "MIT", "notice": notice}
        own.append({**fields, "files": [], "pypi": True})
        texts[notice] = license_text(name)
    listed = [*own, *(carried.components if carried is not None else ())]
    texts.update(notices_and_bill(identifier, listed, carried.digests if carried is not None else {}))
    return texts


def notices_and_bill(identifier: str, listed: list[dict], digests: dict[str, str]) -> dict[str, bytes]:
    """The index of the notices (``documentation/licenses/license.txt``) and the bill of materials
    (``documentation/sbom.cdx.json``, CycloneDX 1.5) of an FMU ``identifier`` that holds the
    components ``listed`` (name, version, SPDX license, notice, files; platform where one), each
    file with its sha256 from ``digests``: an FMU's and a container's alike."""
    from .native.carried import LICENSES

    index = [f"{identifier}: the software this FMU holds and the notice of each (SPDX identifiers).", ""]
    for c in listed:
        where = f" for {c['platform']}" if "platform" in c else ""
        index.append(f"{c['name']} {c['version']} ({c['license']}){where}: {c['notice']}")

    def component(c: dict) -> dict[str, object]:
        entry: dict[str, object] = {"type": "library", "name": c["name"], "version": c["version"]}
        entry["licenses"] = [{"license": {"id": c["license"]}}] if c["license"] != "NOASSERTION" else []
        if c.get("pypi"):
            entry["purl"] = f"pkg:pypi/{c['name']}@{c['version']}"
        properties = [{"name": "wip-fmu:notice", "value": c["notice"]}]
        properties += [{"name": "wip-fmu:platform", "value": c["platform"]}] if "platform" in c else []
        properties += [{"name": "wip-fmu:sbom", "value": c["sbom"]}] if "sbom" in c else []
        properties += [
            {"name": "wip-fmu:file", "value": f"{f} sha256:{digests[f]}"} for f in c["files"] if f in digests
        ]
        return {**entry, "properties": properties}

    bom = {
        "bomFormat": "CycloneDX",
        "specVersion": "1.5",
        "version": 1,
        "metadata": {
            "component": {
                "type": "library",
                "name": identifier,
                "version": __version__,
                "licenses": [{"license": {"id": "MIT"}}],
            },
            "tools": [{"name": "wip-fmu", "version": __version__}],
        },
        "components": [component(c) for c in listed],
    }
    return {
        f"{LICENSES}/license.txt": ("\n".join(index) + "\n").encode(),
        "documentation/sbom.cdx.json": (json.dumps(bom, indent=1) + "\n").encode(),
    }


def documentation_page(xml: str, platforms: list[str]) -> bytes:
    """The FMU's documentation entry point (``documentation/index.html``, FMI 2.0 and 3.0), from its
    model description: what the model is, its variables with their causality, unit, start value
    and description, the platforms it runs on, and where its licenses and bill of materials are."""
    import html
    import xml.etree.ElementTree as ElementTree

    root = ElementTree.fromstring(xml.encode("utf-8"))
    rows = []
    variables = root.find("ModelVariables")
    for variable in variables if variables is not None else []:
        # FMI 2.0: a ScalarVariable with its type as its child; FMI 3.0: the type is the element
        typed = next(iter(variable), variable) if variable.tag == "ScalarVariable" else variable
        cells = [variable.get("name", ""), variable.get("causality", "local"), typed.tag]
        cells += [typed.get("unit", ""), typed.get("start", ""), variable.get("description", "")]
        rows.append("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in cells) + "</tr>")
    model = html.escape(root.get("modelName", ""))
    head = (
        "<tr>"
        + "".join(f"<th>{h}</th>" for h in ("name", "causality", "type", "unit", "start", "description"))
        + "</tr>"
    )
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{model}</title></head>
<body>
<h1>{model}</h1>
<p>{html.escape(root.get("description", ""))}</p>
<p>FMI {html.escape(root.get("fmiVersion", ""))}, made by {html.escape(root.get("generationTool", ""))}.
It carries the Python interpreter it needs for each platform it has binaries for:
{html.escape(", ".join(platforms))}; no Python need be installed.</p>
<p>Licenses: <a href="licenses/license.txt">licenses/license.txt</a> names the software this FMU holds
and the notice of each; <a href="sbom.cdx.json">sbom.cdx.json</a> is its bill of materials (CycloneDX).</p>
<table>
{head}
{chr(10).join(rows)}
</table>
</body></html>
"""
    return page.encode("utf-8")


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
    """``WipDisturbance.fmu`` in ``dest``, whose output ``tau_ex`` is ``total`` (a scenario's disturbance)."""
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
