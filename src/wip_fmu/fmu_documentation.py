"""What an FMU says of itself besides its model description: the license notices of what it holds
(``documentation/licenses/``), its bill of materials (``documentation/sbom.cdx.json``, CycloneDX
1.5) and its documentation page (``documentation/index.html``), for the build's FMUs and the
exports' container alike."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

from . import __version__
from .native import NativeBuildError

if TYPE_CHECKING:
    from .native.carried import Carried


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
