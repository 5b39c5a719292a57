"""Model descriptions, each parsed once per process: the one place the master reads an FMU's
modelDescription.xml. Keyed by the FMU file's resolved path, size and modification time, so that
a rebuilt FMU is read again. Each is parsed and validated against the FMI schema once per machine:
the result is kept beside the FMU's unpacked copy (:mod:`.unpacked`), which later processes load."""

from __future__ import annotations

import functools
import os
import zipfile
from pathlib import Path
from xml.etree import ElementTree

from fmpy import read_model_description
from fmpy.model_description import ModelDescription

from ..errors import InputError
from . import unpacked

#: FMUs whose descriptions are kept (a sweep's worker sees the same few again and again)
KEPT = 64


#: the FMI versions the master runs (an FMI 1.0 FMU has other calls and another schema)
VERSIONS = ("2.", "3.")


def fmi_version(fmu: str | Path) -> str:
    """The ``fmiVersion`` of the FMU file ``fmu``'s model description, from its root element alone."""
    with zipfile.ZipFile(fmu) as archive, archive.open("modelDescription.xml") as xml:
        for _, element in ElementTree.iterparse(xml, events=("start",)):
            return element.get("fmiVersion", "")
    return ""


@functools.lru_cache(maxsize=KEPT)
def _parsed(path: str, _size: int, _mtime_ns: int) -> ModelDescription:
    description = unpacked.parsed_description(Path(path))
    if description is None:
        version = fmi_version(path)
        if not version.startswith(VERSIONS):
            raise InputError(f"it is an FMI {version or '(no version)'} FMU: the master runs FMI 2.0 and 3.0 FMUs")
        description = read_model_description(path)
        unpacked.record_description(Path(path), description)
    return description


def model_description(fmu: str | Path) -> ModelDescription:
    """The model description of the FMU file ``fmu``; the same object while the file is unchanged
    (treat it as read-only)."""
    path = Path(fmu).resolve()
    status = os.stat(path)
    return _parsed(str(path), status.st_size, status.st_mtime_ns)
