"""What a sweep's runs read from the client's disk, carried to workers that cannot see it.

A :class:`Parcel` holds the FMUs of the client's FMU folder that the runs use and every file the
runs' scenarios name (their own FMUs, CSV tables), by content: sha256 -> bytes. A Dask client
registers it as a worker plugin (:mod:`wip_fmu.study.parcel_plugin`), so each worker, a restarted one
too, writes it once into a folder of its own named by the parcel's hash; the runs get only its
manifest and check every file against the client's sha256 before they read it. A run also
refuses a worker whose wip-fmu is not the client's version: the runs' rows must not depend on
where they ran.
"""

from __future__ import annotations

import hashlib
import shutil
import tempfile
import threading
from dataclasses import dataclass, field
from pathlib import Path

from .. import __version__
from ..errors import InputError
from ..files import private_user_folder


class ParcelError(InputError):
    """A parcel that cannot be used on this worker: one line."""


def sha256(content: bytes) -> str:
    return hashlib.sha256(content).hexdigest()


@dataclass(frozen=True)
class Parcel:
    """The files a sweep's runs need, by content, and the wip-fmu version that made it."""

    version: str
    fmus: dict[str, str]  # a file of the client's FMU folder: its name -> sha256
    files: dict[str, str]  # a file the scenarios name, as the client resolved it -> sha256
    contents: dict[str, bytes] = field(repr=False)  # sha256 -> bytes

    @property
    def key(self) -> str:
        """A hash of what the parcel holds: the name of its folder on a worker."""
        text = repr((self.version, sorted(self.fmus.items()), sorted(self.files.items())))
        return sha256(text.encode())[:24]

    def manifest(self) -> Parcel:
        """The parcel without its contents: what a run is given where its worker has them written."""
        return Parcel(self.version, self.fmus, self.files, {})


def pack(fmu_dir: Path, fmus: list[Path], files: list[Path]) -> Parcel:
    """A parcel of ``fmus`` (files of ``fmu_dir``) and ``files`` (named by the scenarios)."""
    contents: dict[str, bytes] = {}

    def add(path: Path) -> str:
        content = path.read_bytes()
        digest = sha256(content)
        contents[digest] = content
        return digest

    inside = {path.name: add(path) for path in fmus if path.resolve().parent == fmu_dir.resolve()}
    named = {str(path): add(path) for path in files}
    return Parcel(__version__, inside, named, contents)


#: the parcels this process has checked: key -> (FMU folder, client path -> local path)
_unpacked: dict[str, tuple[Path, dict[Path, Path]]] = {}
_lock = threading.Lock()


def root() -> Path:
    """Where a worker keeps its parcels: a private folder of this user's under the temporary folder."""
    return private_user_folder("parcels")


def unpack(parcel: Parcel, under: Path | None = None) -> tuple[Path, dict[Path, Path]]:
    """On a worker: the parcel's files written under ``under`` (default :func:`root`) once per
    machine, each checked against its sha256 once per process; (the FMU folder, the client's path
    of each named file -> its path here)."""
    if parcel.version != __version__:
        raise ParcelError(
            f"this worker has wip-fmu {__version__}, the client {parcel.version}: install the same on both"
        )
    with _lock:
        if parcel.key in _unpacked:
            return _unpacked[parcel.key]
        folder = (under or root()) / parcel.key
        if not folder.is_dir():
            if not parcel.contents:
                raise ParcelError(f"{folder}: the sweep's files were not written on this worker")
            _write(parcel, folder)
        # the FMU folder's files by name, the others by content (two tables of one name are two files)
        located = {Path(p): folder / digest / Path(p).name for p, digest in parcel.files.items()}
        placed = [(folder / "fmus" / name, digest) for name, digest in parcel.fmus.items()]
        for path, digest in [*placed, *((located[Path(p)], d) for p, d in parcel.files.items())]:
            if not path.is_file() or sha256(path.read_bytes()) != digest:
                raise ParcelError(f"{path}: not the client's file (sha256 {digest[:12]}...): remove {folder}")
        _unpacked[parcel.key] = (folder / "fmus", located)
        return _unpacked[parcel.key]


def _write(parcel: Parcel, folder: Path) -> None:
    """Write the parcel into a new folder and move it into place whole (two workers of one
    machine may race: the first move wins, the other's copy goes)."""
    folder.parent.mkdir(parents=True, exist_ok=True)
    building = Path(tempfile.mkdtemp(prefix=f".{parcel.key}.", dir=folder.parent))
    try:
        (building / "fmus").mkdir()
        for name, digest in parcel.fmus.items():
            (building / "fmus" / name).write_bytes(parcel.contents[digest])
        for path, digest in parcel.files.items():
            (building / digest).mkdir(exist_ok=True)
            (building / digest / Path(path).name).write_bytes(parcel.contents[digest])
        try:
            building.rename(folder)
        except OSError:
            if not folder.is_dir():
                raise
    finally:
        shutil.rmtree(building, ignore_errors=True)
