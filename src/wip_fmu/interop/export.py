"""A bound scenario handed to other tools: an SSP 1.0 package, or one container FMU of the loop.

Both carry the scenario's disturbance as a ``WipDisturbance`` FMU built from the same code as the
master's sources (``wip_fmu.model.disturbances``), its definition in the FMU's resources: a sum
of sines, noise and CSV tables does not fit in scalar parameters, and a host then needs nothing
but FMI to reproduce it. Start values (initial state, true and nominal models, gains) go in as
SSP parameter bindings, or as the container's start values.
"""

from __future__ import annotations

import hashlib
import json
import re
import shutil
import tempfile
import zipfile
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, indent, register_namespace, tostring

from ..build import build_disturbance_fmu
from ..cosim.system import Connection, Port, VariableInfo
from ..cosim.values import Value
from ..errors import InputError, SetupError
from ..files import check_output, writing
from ..model.disturbances import Sum
from ..native import carried
from ..scenario import Scenario, Setup
from .container_notices import container_documentation

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
DISTURBANCE = "disturbance"
for prefix, uri in (("ssd", SSD), ("ssc", SSC), ("ssv", SSV), ("osp", OSP)):
    register_namespace(prefix, uri)


class ExportError(InputError):
    """A scenario that cannot be exported as asked: one line saying why."""


#: the FMI version of the FMUs the exports hold: SSP 1.0 and fmucontainer predate FMI 3.0
EXPORTED_FMI = 2


def _version_error(scenario: Path, what: str) -> ExportError:
    return ExportError(f"{scenario}: {what}; the exports (SSP 1.0, fmucontainer) hold FMI 2.0 FMUs only")


def check_version(scenario: Scenario) -> None:
    """Refuse a scenario on built FMUs of a version the exports cannot hold, or with components at
    rates of their own, which neither format expresses, before anything is built."""
    if scenario.fmi != EXPORTED_FMI:
        raise _version_error(scenario.path, f"the run is on FMI {scenario.fmi}.0 FMUs ([system] fmi or --fmi)")
    slow = sorted(name for name, period in scenario.settings.periods.items() if period > 1)
    if slow:
        raise ExportError(
            f"{scenario.path}: system.rates.{slow[0]}: a component's own rate cannot be exported (SSP 1.0 and "
            "fmucontainer give one communication step to every component)"
        )


def _disturbance_source(setup: Setup) -> Sum | None:
    """The disturbance to build into an FMU: only ``plant.tau_ex`` can be driven (one FMU, one port)."""
    ports = list(setup.sources)
    if setup.events:
        raise ExportError(f"{setup.scenario.path}: events cannot be exported (other tools have no such notion)")
    if not ports:
        return None
    disturbed = setup.template.disturbed
    if disturbed is None or ports != [disturbed]:
        raise ExportError(f"{setup.scenario.path}: only a disturbance on {disturbed} can be exported, not {ports}")
    if DISTURBANCE in setup.system.interfaces:
        raise ExportError(f"{setup.scenario.path}: a component is already named '{DISTURBANCE}'")
    source = setup.sources[disturbed]
    if not isinstance(source, Sum):  # a function given from Python, not a scenario's disturbance
        raise ExportError(f"{setup.scenario.path}: {disturbed} is driven by a function, which cannot be exported")
    return source


def _members(setup: Setup, work: Path) -> tuple[dict[str, Path], list[Connection]]:
    """Component -> FMU file (with the disturbance FMU, if any) and the connections (with its own)."""
    newer = [name for name, interface in setup.system.interfaces.items() if interface.fmi != EXPORTED_FMI]
    if newer:
        raise _version_error(setup.scenario.path, f"{', '.join(newer)}: an FMI 3.0 FMU")
    fmus = {c.name: Path(c.fmu) for c in setup.system.components}
    connections = list(setup.system.connections)
    total = _disturbance_source(setup)
    if total is not None:
        fmus[DISTURBANCE] = build_disturbance_fmu(work, total)
        assert setup.template.disturbed is not None  # a source on it was found
        connections.append(Connection(Port(DISTURBANCE, "tau_ex"), Port.parse(setup.template.disturbed)))
    return fmus, connections


def _q(namespace: str, tag: str) -> str:
    return f"{{{namespace}}}{tag}"


def _value_text(value: Value) -> str:
    """A start value as SSP and fmucontainer write it: true/false, an integer's digits, a string
    as it is, or the float's repr."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | str):
        return str(value)
    return repr(float(value))


def _type_element(parent: Element, namespace: str, info: VariableInfo | None, enumerations: dict) -> Element:
    """The SSC/SSV element of a variable's type (a Real without ``info``: the disturbance FMU's
    output); an Enumeration's type is also noted in ``enumerations`` (name -> items)."""
    if info is not None and info.type == "Enumeration":
        assert info.declared_type is not None and info.items is not None  # an Enumeration has its type
        enumerations[info.declared_type] = info.items
        return SubElement(parent, _q(namespace, "Enumeration"), name=info.declared_type)
    return SubElement(parent, _q(namespace, "Real" if info is None else info.type))


def system_structure(setup: Setup, resources: dict[str, str], connections: list[Connection]) -> bytes:
    """``SystemStructure.ssd`` for ``setup``: the components (``resources``: name -> path in the
    package), their connectors, their start values as inline parameter bindings (one parameter set
    per component, all named after the scenario), the connections and the default experiment."""
    name = setup.scenario.name
    root = Element(_q(SSD, "SystemStructureDescription"), version="1.0", name=name)
    system = SubElement(root, _q(SSD, "System"), name=name, description=setup.scenario.description)
    elements = SubElement(system, _q(SSD, "Elements"))
    starts = {c.name: c.start_values for c in setup.system.components}
    interfaces = dict(setup.system.interfaces)
    enumerations: dict[str, dict[str, int]] = {}
    for component, source in resources.items():
        element = SubElement(
            elements, _q(SSD, "Component"), name=component, source=source, type="application/x-fmu-sharedlibrary"
        )
        connectors = SubElement(element, _q(SSD, "Connectors"))
        inputs, outputs = (
            (interfaces[component].inputs, interfaces[component].outputs)
            if component in interfaces
            else ([], ["tau_ex"])
        )
        variables = interfaces[component].variables if component in interfaces else {}
        for kind, names in (("input", inputs), ("output", outputs)):
            for variable in names:
                connector = SubElement(connectors, _q(SSD, "Connector"), name=variable, kind=kind)
                _type_element(connector, SSC, variables.get(variable), enumerations)
        if starts.get(component):
            bindings = SubElement(element, _q(SSD, "ParameterBindings"))
            values = SubElement(SubElement(bindings, _q(SSD, "ParameterBinding")), _q(SSD, "ParameterValues"))
            parameter_set = SubElement(values, _q(SSV, "ParameterSet"), version="1.0", name=name)
            parameters = SubElement(parameter_set, _q(SSV, "Parameters"))
            for variable, value in starts[component].items():
                info = interfaces[component].variables[variable]
                element = _type_element(SubElement(parameters, _q(SSV, "Parameter"), name=variable), SSV, info, {})
                if info.type == "Enumeration" and info.items is not None:  # SSV names the item (SSP 1.0, 6.3)
                    value = next(name for name, number in info.items.items() if number == value)
                element.set("value", _value_text(value))
    wires = SubElement(system, _q(SSD, "Connections"))
    # listed by target in the reverse of the Gauss-Seidel order (controller, observer, plant): a
    # host that gets and sets connection by connection in this order (sofirpy) reads the torque
    # after the controller's inputs are set, and cuts the loop at the estimates, which the observer
    # extrapolates when read before its new samples (see the README, "Traps, for any host")
    rank = {name: i for i, name in enumerate(reversed(setup.system.step_order()))}
    for connection in sorted(connections, key=lambda c: rank.get(c.target.component, -1)):
        SubElement(
            wires,
            _q(SSD, "Connection"),
            startElement=connection.source.component,
            startConnector=connection.source.variable,
            endElement=connection.target.component,
            endConnector=connection.target.variable,
        )
    if enumerations:  # the types of the Enumeration connectors, between System and DefaultExperiment
        listed = SubElement(root, _q(SSD, "Enumerations"))
        for type_name, items in enumerations.items():
            enumeration = SubElement(listed, _q(SSC, "Enumeration"), name=type_name)
            for item, number in items.items():
                SubElement(enumeration, _q(SSC, "Item"), name=item, value=str(number))
    settings = setup.settings
    experiment = SubElement(
        root, _q(SSD, "DefaultExperiment"), startTime=repr(settings.start), stopTime=repr(settings.stop)
    )
    annotation = SubElement(
        SubElement(experiment, _q(SSD, "Annotations")), _q(SSC, "Annotation"), type="com.opensimulationplatform"
    )
    SubElement(
        SubElement(annotation, _q(OSP, "Algorithm")), _q(OSP, "FixedStepAlgorithm"), baseStepSize=repr(settings.step)
    )
    indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="utf-8") + b"\n"


def export_ssp(setup: Setup, target: Path) -> Path:
    """Write the SSP 1.0 package of ``setup`` to ``target`` (``SystemStructure.ssd`` and ``resources/``)."""
    check_output(target)
    with tempfile.TemporaryDirectory(prefix="wipfmu_ssp_") as tmp:
        fmus, connections = _members(setup, Path(tmp))
        resources: dict[str, str] = {}
        by_content: dict[str, str] = {}  # one copy of an FMU that several components use
        for component, fmu in fmus.items():
            digest = hashlib.sha256(fmu.read_bytes()).hexdigest()
            resources[component] = by_content.setdefault(digest, f"resources/{component}.fmu")
        ssd = system_structure(setup, resources, connections)
        with writing(target) as partial, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as package:
            package.writestr("SystemStructure.ssd", ssd)
            written = set()
            for component, entry in resources.items():
                if entry not in written:
                    package.write(fmus[component], entry)
                    written.add(entry)
    return target


def export_container(setup: Setup, target: Path) -> Path:
    """One FMU of the whole loop (fmu-manipulation-toolbox's container, its FMUs stepped side by side
    on the values of the last point: our master's Jacobi) that exposes every component output as
    ``component.variable``. (A sequential container would set each FMU's inputs just before its
    step, which FMI 2.0 reads as the inputs at the step's start, not its end.)"""
    check_output(target)
    try:
        from fmu_manipulation_toolbox.assembly import Assembly
    except ImportError as error:
        raise SetupError(
            f"export-container needs fmu-manipulation-toolbox, which is not installed ({error}): install "
            "wip-fmu's extra 'container' (pip install -e '.[container]' in a checkout, 'wip-fmu[container]' else)"
        ) from None
    with tempfile.TemporaryDirectory(prefix="wipfmu_container_") as tmp:
        work = Path(tmp)
        fmus, connections = _members(setup, work / "disturbance")
        order = ([DISTURBANCE] if DISTURBANCE in fmus else []) + setup.system.step_order()
        files = {}
        for component in order:
            # the container names its internal links after the embedded file: keep those apart
            # from the outputs it exposes as component.variable
            files[component] = f"{component}_{fmus[component].stem}.fmu"
            shutil.copy(fmus[component], work / files[component])
        interfaces = setup.system.interfaces
        description = {
            "name": target.name,
            "step_size": setup.settings.step,
            "mt": False,
            "sequential": False,
            "auto_link": False,
            "auto_input": False,
            "auto_output": False,
            "auto_parameter": False,
            "fmu": [files[c] for c in order],
            "link": [
                [files[c.source.component], c.source.variable, files[c.target.component], c.target.variable]
                for c in connections
            ],
            "output": [[files[c], o, f"{c}.{o}"] for c in order if c in interfaces for o in interfaces[c].outputs],
            "start": [
                [files[c.name], name, _value_text(value)]
                for c in setup.system.components
                for name, value in c.start_values.items()
            ],
        }
        (work / "container.json").write_text(json.dumps(description, indent=1))
        assembly = Assembly(work / "container.json", fmu_directory=work)
        assembly.make_fmu()
        built = work / target.name
        if not built.is_file():
            raise ExportError(f"fmucontainer wrote no {built.name}")
        with writing(target) as partial:
            _with_experiment(built, partial, setup.settings.start, setup.settings.stop)
    return target


def _missing_container_libraries(entries: dict[str, bytes]) -> dict[str, bytes]:
    """``binaries/<folder>/<identifier>.so`` for each Linux platform that every embedded FMU
    (``resources/<n>/``) holds a binary for and the container does not, or holds for a newer glibc
    than zig targets (the toolbox's wheel ships linux64, needing glibc 2.34, win64 and darwin64):
    compiled from the toolbox's sources, ``container_binary.py``."""
    from ..native.platforms import PLATFORMS, cross_compiled, platforms_in
    from .container_binary import container_library

    embedded = sorted(
        {name.split("/")[1] for name in entries if re.match(r"resources/[^/]+/modelDescription\.xml$", name)}
    )
    held = [
        set(platforms_in([n[len(f"resources/{e}/") :] for n in entries if n.startswith(f"resources/{e}/")]))
        for e in embedded
    ]
    own = {p for p in platforms_in(list(entries)) if not (p.endswith("-linux") and cross_compiled(PLATFORMS[p]))}
    missing = set.intersection(*held) - own if held else set()
    identifier = re.search(rb'modelIdentifier="([^"]+)"', entries["modelDescription.xml"])
    if identifier is None:
        raise ExportError("fmucontainer wrote a model description with no modelIdentifier")
    name = identifier[1].decode()
    return {PLATFORMS[p].binary(2, name): container_library(p) for p in sorted(missing) if PLATFORMS[p].suffix == ".so"}


def _with_experiment(source: Path, target: Path, start: float, stop: float) -> None:
    """Copy the container FMU with the scenario's start and stop time in its DefaultExperiment
    (fmucontainer takes the largest of the embedded FMUs' stop times), the interpreters its
    FMUs carry held once (``carried.share``: one copy of each instead of four), and the container's
    library for each platform that all its FMUs hold and the toolbox's wheel has none for, and a
    documentation/ of its own (``container_notices.py``)."""
    with zipfile.ZipFile(source) as archive:
        infos = {info.filename: info for info in archive.infolist() if not info.is_dir()}
        entries = {name: archive.read(info) for name, info in infos.items()}
    entries = carried.share(entries)
    entries.update(_missing_container_libraries(entries))
    entries.update(container_documentation(entries))
    with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in entries.items():
            if name == "modelDescription.xml":
                xml = data.decode("utf-8")
                xml = re.sub(r'(<DefaultExperiment\b[^>]*?) startTime="[^"]*"', rf'\1 startTime="{start!r}"', xml)
                xml = re.sub(r'(<DefaultExperiment\b[^>]*?) stopTime="[^"]*"', rf'\1 stopTime="{stop!r}"', xml)
                data = xml.encode("utf-8")
            info = infos.get(name) or zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
            if name not in infos:
                info.external_attr = (0o755 if ".so" in name else 0o644) << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            archive.writestr(info, data)
