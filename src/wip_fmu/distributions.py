"""The distributions installed beside wip-fmu, found by their ``NAME-VERSION.dist-info`` folders
on ``sys.path`` (the wheel format's rule) without importing them or importlib.metadata, which costs
a command line 15-40 ms; importlib.metadata where no such folder is found (an older install)."""

from __future__ import annotations

import functools
import os
import sys
from pathlib import Path


def _dist_info(package: str) -> tuple[str, str] | None:
    """(the site folder, the version) of the first ``package`` installed on ``sys.path``."""
    prefix = f"{package.replace('-', '_')}-"
    for folder in sys.path:
        for name in _names(folder or "."):
            if name.startswith(prefix) and name.endswith(".dist-info"):
                return folder or ".", name[len(prefix) : -len(".dist-info")]
    return None


@functools.cache
def _names(folder: str) -> tuple[str, ...]:
    """The names in ``folder`` (none where it cannot be listed), listed once per process: a run
    asks for seven packages' versions."""
    try:
        return tuple(os.listdir(folder))
    except OSError:
        return ()


def installed_version(package: str) -> str | None:
    """The version of the distribution ``package`` installed, or None when there is none."""
    found = _dist_info(package)
    if found is not None:
        return found[1]
    from importlib import metadata

    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None


def package_folder(package: str) -> Path:
    """The folder of the import package ``package`` of the distribution of that name, as installed
    (not whatever ``import package`` would find first: an FMU's copy may be on sys.path)."""
    found = _dist_info(package)
    if found is not None and (Path(found[0]) / package / "__init__.py").is_file():
        return Path(found[0]) / package
    from importlib import metadata

    return Path(str(metadata.distribution(package).locate_file(package)))
