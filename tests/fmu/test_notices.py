"""What an FMU holds for a legal and a tool review: the license notice of every piece of software
it carries (documentation/licenses/, its index license.txt), a bill of materials
(documentation/sbom.cdx.json, CycloneDX 1.5) that accounts for every carried file by its sha256,
its documentation page and its icon."""

from __future__ import annotations

import hashlib
import json
import zipfile
from pathlib import Path

import pytest

from wip_fmu.native.carried_entries import is_carried
from wip_fmu.native.platforms import PLATFORMS

from .test_platforms import container  # noqa: F401 (the fixture)

#: a line each notice of these must hold (the texts' own words)
EXPECTED = {
    "CPython": "PYTHON SOFTWARE FOUNDATION LICENSE",
    "libpython3.11": "PYTHON SOFTWARE FOUNDATION LICENSE",
    "libffi8": "libffi",
    "libuuid1": "util-linux",
    "libexpat1": "expat",
    "zlib1g": "Jean-loup Gailly",
    "wip-fmu": "MIT License",
    "pythonfmu": "MIT License",
    "pythonfmu3": "MIT License",
    "expat (in pyexpat)": "Thai Open Source Software Center",
}


def test_every_carried_file_is_in_the_bill_of_materials_with_its_notice(fmus, fmus3):
    for fmu in [*fmus.values(), *fmus3.values()]:
        with zipfile.ZipFile(fmu) as archive:
            names = set(archive.namelist())
            bom = json.loads(archive.read("documentation/sbom.cdx.json"))
            index = archive.read("documentation/licenses/license.txt").decode()
            assert bom["bomFormat"] == "CycloneDX" and bom["metadata"]["component"]["name"] == fmu.stem
            covered: dict[str, str] = {}
            platforms = set()
            for component in bom["components"]:
                properties = {}
                for p in component["properties"]:
                    properties.setdefault(p["name"], []).append(p["value"])
                notice = properties["wip-fmu:notice"][0]
                text = archive.read(notice).decode("utf-8", "replace")
                assert notice in index and EXPECTED.get(component["name"], "") in text, (fmu, component["name"])
                platforms.update(properties.get("wip-fmu:platform", []))
                for entry in properties.get("wip-fmu:file", []):
                    name, digest = entry.rsplit(" sha256:", 1)
                    assert hashlib.sha256(archive.read(name)).hexdigest() == digest, (fmu, name)
                    assert name not in covered, (fmu, name, "listed twice")
                    covered[name] = component["name"]
            carried = {n for n in names if is_carried(n) and not n.endswith("/")}
            assert carried == set(covered), (fmu, sorted(carried ^ set(covered))[:5])
            assert platforms == set(PLATFORMS)
            windows = next(c for c in bom["components"] if c["name"] == "CPython" and
                           {"name": "wip-fmu:platform", "value": "x86_64-windows"} in c["properties"])  # fmt: skip
            windows_notice = next(p["value"] for p in windows["properties"] if p["name"] == "wip-fmu:notice")
            assert "Microsoft Distributable Code" in archive.read(windows_notice).decode()  # vcruntime's terms


def test_the_documentation_page_lists_every_variable_and_links_what_the_fmu_holds(fmus, fmus3):
    """documentation/index.html, the entry point tools show beside an FMU (FMI 2.0 and 3.0): one row
    per variable of the model description, and each of its links names an entry of the FMU."""
    import re

    from fmpy import read_model_description

    for fmu in [*fmus.values(), *fmus3.values()]:
        with zipfile.ZipFile(fmu) as archive:
            page = archive.read("documentation/index.html").decode()
            names = set(archive.namelist())
        variables = read_model_description(str(fmu)).modelVariables
        rows = re.findall(r"<tr><td>([^<]*)</td>", page)
        assert rows == [v.name for v in variables], fmu
        for link in re.findall(r'href="([^"]+)"', page):
            assert f"documentation/{link}" in names, (fmu, link)


def test_the_bill_of_materials_is_valid_cyclonedx(fmus, fmus3):
    """By CycloneDX's own validator (cyclonedx-python-lib, its 1.5 JSON schema, strict)."""
    from cyclonedx.schema import SchemaVersion
    from cyclonedx.validation.json import JsonStrictValidator

    validator = JsonStrictValidator(SchemaVersion.V1_5)
    for fmu in [*fmus.values(), *fmus3.values()]:
        with zipfile.ZipFile(fmu) as archive:
            error = validator.validate_str(archive.read("documentation/sbom.cdx.json").decode())
        assert error is None, (fmu, error)


def test_each_fmu_has_its_icon_where_its_fmi_version_puts_it(fmus, fmus3):
    for fmi, built in ((2, fmus), (3, fmus3)):
        for fmu in built.values():
            with zipfile.ZipFile(fmu) as archive:
                icon = archive.read("model.png" if fmi == 2 else "terminalsAndIcons/icon.png")
            assert icon.startswith(b"\x89PNG\r\n\x1a\n"), fmu


@pytest.mark.slow  # the container's build: 6 s on a quiet 2-core machine
def test_the_container_has_its_own_notices_bill_of_materials_and_page(container):  # noqa: F811
    """The container FMU's top: the toolbox's notice (its container library), wip-fmu's and those of
    the interpreters held once at its top, each in license.txt and the text its notice must hold; a
    valid CycloneDX bill listing every file under binaries/ and resources/ once, with its sha256 (an
    embedded FMU's files as that FMU's component, naming its own bill); a page whose links resolve."""
    import re

    from cyclonedx.schema import SchemaVersion
    from cyclonedx.validation.json import JsonStrictValidator

    expected = {**EXPECTED, "fmu-manipulation-toolbox": "Redistribution and use in source and binary forms"}
    with zipfile.ZipFile(container) as archive:
        names = [n for n in archive.namelist() if not n.endswith("/")]
        text = archive.read("documentation/sbom.cdx.json").decode()
        assert JsonStrictValidator(SchemaVersion.V1_5).validate_str(text) is None
        bom, index = json.loads(text), archive.read("documentation/licenses/license.txt").decode()
        covered: dict[str, str] = {}
        platforms = set()
        for component in bom["components"]:
            properties: dict[str, list[str]] = {}
            for p in component["properties"]:
                properties.setdefault(p["name"], []).append(p["value"])
            notice = properties["wip-fmu:notice"][0]
            assert notice in index and expected.get(component["name"], "") in archive.read(notice).decode(
                "utf-8", "replace"
            ), component["name"]
            platforms.update(properties.get("wip-fmu:platform", []))
            for sbom in properties.get("wip-fmu:sbom", []):
                assert sbom in names
            for entry in properties.get("wip-fmu:file", []):
                name, digest = entry.rsplit(" sha256:", 1)
                assert hashlib.sha256(archive.read(name)).hexdigest() == digest and name not in covered, name
                covered[name] = component["name"]
        assert {n for n in names if n.startswith(("binaries/", "resources/"))} == set(covered)
        assert platforms == set(PLATFORMS)
        assert {covered[n] for n in names if n.startswith("binaries/")} == {"fmu-manipulation-toolbox"}
        page = archive.read("documentation/index.html").decode()
    for link in re.findall(r'href="([^"]+)"', page):
        assert str(Path("documentation", link)).replace("documentation/../", "") in names, link
