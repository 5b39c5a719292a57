"""The container FMU's own ``documentation/``: what it holds at its top, beside the FMUs it embeds
(each of which keeps its own ``documentation/`` under ``resources/<name>/``).

- ``licenses/``: fmu-manipulation-toolbox's notice (BSD-2-Clause; its container library is every
  binary of the container), wip-fmu's, and those of the interpreters the embedded FMUs share at the
  container's top (``carried.share``), copied from the first embedded FMU that carries each;
- ``sbom.cdx.json``: a component for each of those, and one for each embedded FMU, naming its own
  bill of materials; every file under ``binaries/`` and ``resources/`` listed once with its sha256;
- ``index.html``: the embedded FMUs and the links to the above.
"""

from __future__ import annotations

import hashlib
import html
import json
import re
from importlib import metadata

from ..native.carried import LICENSES, folder

TOOLBOX = "fmu-manipulation-toolbox"


def container_documentation(entries: dict[str, bytes]) -> dict[str, bytes]:
    """The container's ``documentation/`` entries (archive name -> content) for its ``entries``
    (the interpreters already shared, the container libraries in place)."""
    from ..fmu_documentation import license_text, notices_and_bill

    described = re.search(rb'modelIdentifier="([^"]+)"', entries["modelDescription.xml"])
    identifier = described[1].decode() if described else "container"
    embedded = sorted({m[1] for n in entries if (m := re.fullmatch(r"resources/([^/]+)/modelDescription\.xml", n))})
    texts: dict[str, bytes] = {}
    listed: list[dict] = []
    for name, license_id, files in (
        ("wip-fmu", "MIT", []),
        (TOOLBOX, metadata.metadata(TOOLBOX)["License-Expression"] or "BSD-2-Clause", _toolbox_files(entries)),
    ):
        notice = f"{LICENSES}/{name}.txt"
        texts[notice] = license_text(name)
        listed.append({"name": name, "version": metadata.version(name), "license": license_id, "notice": notice,
                       "files": files, "pypi": True})  # fmt: skip
    listed += _shared_interpreters(entries, embedded, texts)
    for name in embedded:
        root = f"resources/{name}/"
        sbom = f"{root}documentation/sbom.cdx.json"
        version = json.loads(entries[sbom])["metadata"]["component"]["version"] if sbom in entries else "unknown"
        notice = f"{root}{LICENSES}/license.txt"
        listed.append({"name": name, "version": version, "license": "MIT", "notice": notice, "sbom": sbom,
                       "files": _under(entries, root)})  # fmt: skip
    digests = {name: hashlib.sha256(data).hexdigest() for name, data in entries.items()}
    texts.update(notices_and_bill(identifier, listed, digests))
    texts["documentation/index.html"] = _page(identifier, embedded, listed)
    return texts


def _toolbox_files(entries: dict[str, bytes]) -> list[str]:
    """The container library of each platform and its configuration (the files directly in resources/)."""
    top = [name for name in entries if re.fullmatch(r"resources/[^/]+", name)]
    return sorted([*_under(entries, "binaries/"), *top])


def _under(entries: dict[str, bytes], prefix: str) -> list[str]:
    return sorted(name for name in entries if name.startswith(prefix) and not name.endswith("/"))


def _shared_interpreters(entries: dict[str, bytes], embedded: list[str], texts: dict[str, bytes]) -> list[dict]:
    """The components of the interpreters held once at the container's top: each (platform, name)
    that an embedded FMU lists, once, with its notice copied to the container's licenses and the
    top's files of it (a file no embedded list names, the union of the stdlib archives, is CPython's)."""
    found: list[dict] = []
    for name in embedded:
        sbom = f"resources/{name}/documentation/sbom.cdx.json"
        for component in json.loads(entries[sbom])["components"] if sbom in entries else []:
            properties: dict[str, list[str]] = {}
            for p in component["properties"]:
                properties.setdefault(p["name"], []).append(p["value"])
            platform = next(iter(properties.get("wip-fmu:platform", [])), None)
            if platform is None or any((c["platform"], c["name"]) == (platform, component["name"]) for c in found):
                continue
            notice = properties["wip-fmu:notice"][0]
            texts[notice] = entries[f"resources/{name}/{notice}"]
            files = [entry.rsplit(" sha256:", 1)[0] for entry in properties.get("wip-fmu:file", [])]
            license_id = component["licenses"][0]["license"]["id"] if component.get("licenses") else "NOASSERTION"
            fields = {"name": component["name"], "version": component["version"], "license": license_id}
            held = [f for f in files if f in entries]
            found.append({**fields, "notice": notice, "platform": platform, "files": held})
    platforms = {c["platform"] for c in found}
    for platform in platforms:
        top = set(_under(entries, f"resources/{folder(platform)}/"))
        named = {f for c in found if c["platform"] == platform for f in c["files"]}
        python = next(c for c in found if c["platform"] == platform and c["name"] == "CPython")
        python["files"] = sorted({*python["files"], *(top - named)})
    return found


def _page(identifier: str, embedded: list[str], listed: list[dict]) -> bytes:
    rows = "\n".join(
        f'<tr><td>{html.escape(name)}</td><td><a href="../resources/{html.escape(name)}/documentation/index.html">'
        f"its documentation</a></td></tr>"
        for name in embedded
    )
    software = "\n".join(
        f"<li>{html.escape(c['name'])} {html.escape(c['version'])} ({html.escape(c['license'])})"
        f"{' for ' + html.escape(c['platform']) if 'platform' in c else ''}</li>"
        for c in listed
        if c["name"] not in embedded
    )
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{html.escape(identifier)}</title></head>
<body>
<h1>{html.escape(identifier)}: a container FMU</h1>
<p>This FMU runs the FMUs below as one co-simulation (fmu-manipulation-toolbox's container, made by
<code>wip-fmu export-container</code>); each keeps its own documentation, licenses and bill of materials.</p>
<table><tr><th>FMU</th><th>documentation</th></tr>
{rows}
</table>
<p>What the container holds at its top:</p>
<ul>
{software}
</ul>
<p>Licenses: <a href="licenses/license.txt">licenses/license.txt</a> names each with its notice;
<a href="sbom.cdx.json">sbom.cdx.json</a> is the bill of materials (CycloneDX), every file with its sha256.</p>
</body></html>
"""
    return page.encode()
