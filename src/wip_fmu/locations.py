"""Where the shipped scenarios and sweeps are, and where the FMUs are built.

In a checkout (this package under ``src/`` beside ``pyproject.toml``) they are the repository's
``scenarios/``, ``sweeps/`` and ``fmus/``. Installed from a wheel, the scenarios and sweeps are the
copies the build put into the package (``wip_fmu/shipped/``, see ``setup.py``), and the FMUs are
built into a per-user cache keyed by the package's version and the code's hash, never into the
working folder.
"""

from __future__ import annotations

import os
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
_ROOT = PACKAGE.parents[1]
CHECKOUT = _ROOT if PACKAGE.parent.name == "src" and (_ROOT / "pyproject.toml").is_file() else None


def shipped(kind: str) -> Path:
    """The folder of the shipped ``scenarios`` or ``sweeps``."""
    return CHECKOUT / kind if CHECKOUT is not None else PACKAGE / "shipped" / kind


def find(given: str, kind: str) -> Path:
    """A scenario or sweep file: ``given`` as a path if it exists (a path wins), else the shipped
    file of that name (what ``wip-fmu list`` prints). None of either: an error naming both."""
    from .errors import InputError

    path = Path(given)
    if path.exists() or path.suffix or os.sep in given:
        return path
    folder = shipped(kind)
    candidate = folder / f"{given}.toml"
    if candidate.is_file():
        return candidate
    names = ", ".join(sorted(p.stem for p in folder.glob("*.toml"))) or "none"
    raise InputError(f"{given}: no such file, and no shipped {kind[:-1]} of that name in {folder} (shipped: {names})")


def fmu_folder(fmi: int = 2) -> Path:
    """Where the FMUs of FMI version ``fmi`` are built by default: the checkout's ``fmus/``, else
    the per-user cache (:func:`~wip_fmu.files.user_cache_folder`: ``~/.cache/wip-fmu/<version>-<hash>/``,
    beside the build's own cache, ``build/``); the FMI 3.0 ones in its ``fmi3/``."""
    if CHECKOUT is not None:
        folder = CHECKOUT / "fmus"
    else:
        from . import __version__
        from .bundle import bundle_name
        from .files import user_cache_folder

        folder = user_cache_folder(f"{__version__}-{bundle_name().removeprefix('wipfmu_')}")
    return folder / "fmi3" if fmi == 3 else folder


def folder_problem(folder: Path, names: tuple[str, ...], what: str) -> str | None:
    """Why ``folder`` cannot hold the files ``names`` of ``what`` (a run's result, a sweep), or
    None: a file in its path, a parent that cannot be written, a folder where a file must go."""
    from .files import unwritable_parent

    existing = next(parent for parent in [folder, *folder.parents] if parent.exists())
    if not existing.is_dir():
        return f"{folder}: cannot be a folder: {existing} is a file"
    unwritable = unwritable_parent(folder / names[0]) if names else None  # the files go inside the folder
    if unwritable is not None:
        return f"{folder}: cannot write into {unwritable}"
    for name in names:
        target = folder / name
        if target.exists() and not target.is_file():
            return f"{target}: is in the way of the {what} (not a file)"
    return None


def results_folder(name: str, source: Path) -> Path:
    """The default results folder ``results/<name>`` of a scenario or sweep file ``source``; a name
    that would lead out of ``results/`` or hide the folder (``..``, ``.``, a leading dot) is refused."""
    from .errors import InputError

    if not name or name.startswith(".") or "/" in name:
        raise InputError(f"{source}: its name '{name}' cannot name a folder under results/: give -o FOLDER")
    return Path("results") / name
